#include "prep/babel.h"

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/text.h"
#include "formats/npy.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;
using core::InputError;
using nlohmann::json;

double Seconds(const json& v, const std::string& source, const std::string& field) {
  if (!v.is_number()) throw InputError(source, field, "expected a number of seconds, found " + std::string(v.type_name()));
  const double t = v.get<double>();
  if (!std::isfinite(t) || t < 0 || t > 1e7)
    throw InputError(source, field, "expected a time in [0, 1e7] s, found " + std::to_string(t));
  return t;
}

std::string Text(const json& v, const std::string& source, const std::string& field) {
  if (!v.is_string()) throw InputError(source, field, "expected a string, found " + std::string(v.type_name()));
  const std::string s = v.get<std::string>();
  if (!core::IsValidUtf8(s)) throw InputError(source, field, "not valid UTF-8");
  return s;
}

}  // namespace

std::vector<BabelEntry> ParseBabelJson(const std::string& text, const std::string& source,
                                       uint8_t split) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError(source, "", std::string("not JSON: ") + e.what());
  }
  if (!root.is_object())
    throw InputError(source, "", "expected an object of entries keyed by babel_sid, found " +
                                     std::string(root.type_name()));
  std::vector<BabelEntry> entries;
  for (const auto& [sid, e] : root.items()) {
    const std::string where = "[" + core::QuoteForError(sid) + "]";
    if (!e.is_object()) throw InputError(source, where, "expected an object");
    BabelEntry entry;
    entry.sid = core::EscapeInvalidUtf8(sid);
    entry.split = split;
    if (!e.contains("feat_p")) throw InputError(source, where + "['feat_p']", "missing");
    entry.feat_p = Text(e["feat_p"], source, where + "['feat_p']");
    if (!e.contains("dur")) throw InputError(source, where + "['dur']", "missing");
    entry.dur = Seconds(e["dur"], source, where + "['dur']");
    const bool frame = e.contains("frame_ann") && !e["frame_ann"].is_null();
    const char* kind = frame ? "frame_ann" : "seq_ann";
    entry.frame_level = frame;
    if (!e.contains(kind) || e[kind].is_null()) {
      entries.push_back(std::move(entry));  // no annotation: no segment
      continue;
    }
    const json& ann = e[kind];
    const std::string at = where + "['" + kind + "']['labels']";
    if (!ann.is_object() || !ann.contains("labels") || !ann["labels"].is_array())
      throw InputError(source, at, "expected a list of labels");
    size_t k = 0;
    for (const json& label : ann["labels"]) {
      const std::string lat = at + "[" + std::to_string(k++) + "]";
      if (!label.is_object()) throw InputError(source, lat, "expected an object");
      BabelSegment seg;
      if (label.contains("seg_id") && label["seg_id"].is_string()) seg.seg_id = Text(label["seg_id"], source, lat);
      if (label.contains("act_cat") && !label["act_cat"].is_null()) {
        if (!label["act_cat"].is_array())
          throw InputError(source, lat + "['act_cat']", "expected a list of categories");
        for (const json& c : label["act_cat"]) seg.act_cats.push_back(Text(c, source, lat + "['act_cat']"));
      }
      if (frame) {
        if (!label.contains("start_t") || !label.contains("end_t"))
          throw InputError(source, lat, "a frame_ann label needs start_t and end_t");
        seg.start_t = Seconds(label["start_t"], source, lat + "['start_t']");
        seg.end_t = Seconds(label["end_t"], source, lat + "['end_t']");
        if (seg.end_t < seg.start_t)
          throw InputError(source, lat, "end_t " + std::to_string(seg.end_t) + " is before start_t " +
                                            std::to_string(seg.start_t));
      } else {
        seg.start_t = 0;
        seg.end_t = entry.dur;
      }
      entry.segments.push_back(std::move(seg));
    }
    entries.push_back(std::move(entry));
  }
  return entries;
}

std::vector<BabelEntry> ReadBabelFolder(const std::string& folder) {
  std::vector<BabelEntry> all;
  bool any = false;
  for (const auto& [name, split] : {std::pair<const char*, uint8_t>{"train.json", 0}, {"val.json", 1}}) {
    const std::string path = (fs::path(folder) / name).string();
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) continue;
    any = true;
    if (fs::file_size(path, ec) > (uint64_t{1} << 30))
      throw InputError(path, "", "larger than 1 GiB: not a BABEL annotation file");
    const std::vector<uint8_t> bytes = formats::ReadFileBytes(path);
    std::vector<BabelEntry> part = ParseBabelJson(std::string(bytes.begin(), bytes.end()), path, split);
    for (BabelEntry& e : part) all.push_back(std::move(e));
  }
  if (!any)
    throw InputError(folder, "", "has neither train.json nor val.json (BABEL's babel_v1.0_release folder)");
  return all;
}

const std::vector<std::string>& BabelActionCategories() {
  static const std::vector<std::string> kCategories = {
      "walk", "stand", "hand movements", "turn", "interact with / use object", "arm movements",
      "t pose", "step", "backwards movement", "raising body part", "look", "touch object",
      "stretch", "jump", "circular movement", "legs movement", "forwards movement", "sit", "run",
      "place something", "take/pick something up", "throw", "touching body parts", "bend",
      "foot movement", "kick", "move up/down incline", "stand up", "a pose", "lowering body part",
      "sideways movement", "actions with ball", "gesture", "head movements", "jog",
      "grasp object", "greet", "waist movements", "move something", "dance", "lift something",
      "knee movement", "exercise / training", "swing body part", "catch", "lean", "sports moves",
      "touching face", "poses", "clean something", "punch", "squat", "scratch", "perform",
      "play sport", "hop", "cross limbs", "stumble", "balance", "grab person / body part",
      "kneel", "shake", "clap", "spin", "martial arts", "crouch", "knock", "crawl", "adjust",
      "animal behavior", "twist", "upper body movement", "telephone call", "bow",
      "touch ground", "hit", "shoulder movements", "tap", "skip", "support", "spread",
      "rolling motion", "play instrument", "jump rope", "play catch", "evade", "drink", "lie",
      "communicate (vocalize)", "point", "side to side movement", "protect", "stop",
      "give something", "pour", "wrist movements", "wait", "jumping jacks", "dribble",
      "shuffle", "swim", "rub", "limp", "mix", "press something", "open something", "golf",
      "cartwheel", "sudden movement", "trip", "leap", "sway", "stagger", "stances", "duck",
      "get injured", "check", "flap", "lunge", "slide", "shrug", "yoga", "salute", "eat",
      "sneak", "tie", "wiggle", "zombie", "relax", "mime", "flip", "shivering", "style hair",
      "wash", "pray", "play", "draw", "interact with rope", "wobble", "release", "march",
      "stroke", "swipe", "listen", "fall", "rocking movement", "strafe", "hang", "search",
      "flail arms"};
  return kCategories;
}

}  // namespace dsag::prep
