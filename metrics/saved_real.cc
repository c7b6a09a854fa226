#include "metrics/saved_real.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "formats/motion_set.h"

namespace dsag::metrics {

namespace {
constexpr char kSavedRealFormat[] = "dsag-real-side";
}  // namespace

bool IsSavedReal(const std::string& path) {
  if (formats::DetectMotionFile(path) != formats::MotionFileKind::kNpz) return false;
  const std::vector<std::string> keys = formats::ListNpzKeys(path);
  return std::find(keys.begin(), keys.end(), "dsag_real_meta") != keys.end();
}

RealSide SavedRealFromNpz(const formats::NpzArchive& a, const std::string& path) {
  if (!a.count("dsag_real_meta"))
    throw core::InputError(path, "dsag_real_meta", "missing: not a file --save-real wrote");
  nlohmann::json meta;
  try {
    const std::vector<std::string> text = a.at("dsag_real_meta").ToStrings();
    if (text.size() != 1) throw core::InputError(path, "dsag_real_meta", "expected one string");
    meta = nlohmann::json::parse(text[0]);
    if (meta.value("format", "") != kSavedRealFormat || meta.value("format_version", 0) != 1)
      throw core::InputError(path, "dsag_real_meta",
                             std::string("expected format ") + kSavedRealFormat + " version 1");
  } catch (const nlohmann::json::exception& e) {
    throw core::InputError(path, "dsag_real_meta", std::string("is not valid: ") + e.what());
  }
  RealSide r;
  r.saved = true;
  try {
    r.describe = path + " (saved from " + meta.at("real").get<std::string>() + ")";
    r.class_names = meta.at("class_names").get<std::vector<std::string>>();
    r.class_source_ids = meta.at("class_source_ids").get<std::vector<int>>();
    r.topology = meta.at("topology").is_null() ? "" : meta.at("topology").get<std::string>();
    r.saved_classifier =
        meta.at("classifier_checksum").is_null() ? "" : meta.at("classifier_checksum").get<std::string>();
    r.json = meta.at("inputs_real");
    r.saved_length = meta.at("length_policy").get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    throw core::InputError(path, "dsag_real_meta", std::string("incomplete: ") + e.what());
  }
  r.table_from = r.describe;
  ScoreSide& s = r.side;
  s.name = r.describe;
  for (const char* key : {"joints", "classes"})
    if (!a.count(key)) throw core::InputError(path, key, "missing from a saved real side");
  const formats::NpyArray& j = a.at("joints");
  if (j.shape.size() != 3 || j.dtype != formats::DType::kFloat32)
    throw core::InputError(path, "joints", "expected float32 (N, T, values per frame)");
  s.n = j.shape[0], s.frames = j.shape[1], s.dim = j.shape[2];
  s.joints = j.ToFloat();
  const std::vector<int64_t> classes = a.at("classes").ToInt64();
  if (static_cast<int64_t>(classes.size()) != s.n)
    throw core::InputError(path, "classes", "expected one per row of joints");
  for (int64_t v : classes) {
    if (v < 0 || v >= static_cast<int64_t>(r.class_names.size()))
      throw core::InputError(path, "classes", "a class outside the saved class table");
    s.classes.push_back(static_cast<int>(v));
  }
  if (r.json.is_object() && r.json.contains("joints_checksum") && r.json["joints_checksum"].is_string())
    s.raw_checksum = r.json["joints_checksum"].get<std::string>();
  r.has_features = a.count("features") > 0;
  if (r.has_features) {
    for (const char* key : {"logits", "target"})
      if (!a.count(key)) throw core::InputError(path, key, "missing beside features");
    const formats::NpyArray& f = a.at("features");
    const formats::NpyArray& l = a.at("logits");
    if (f.shape.size() != 2 || f.shape[0] != s.n || l.shape.size() != 2 || l.shape[0] != s.n)
      throw core::InputError(path, "features", "expected (N, F) features and (N, C) logits");
    s.feature_dim = f.shape[1];
    s.num_logits = static_cast<int>(l.shape[1]);
    s.features = f.ToFloat();
    s.logits = l.ToFloat();
    for (int64_t v : a.at("target").ToInt64()) s.target.push_back(static_cast<int>(v));
    if (static_cast<int64_t>(s.target.size()) != s.n)
      throw core::InputError(path, "target", "expected one per row");
  }
  for (float v : s.joints)
    if (!std::isfinite(v)) throw core::InputError(path, "joints", "holds NaN or infinity");
  return r;
}

void WriteSavedReal(const std::string& path, const RealSide& r, const ScoreOptions& o,
                    int actors, const std::string& classifier_checksum,
                    const std::vector<int64_t>& rows, const std::string& version) {
  if (std::filesystem::exists(path))
    throw core::InputError(path, "", "exists; --save-real never overwrites (remove it first)");
  const ScoreSide& s = r.side;
  std::vector<float> joints, features, logits;
  std::vector<int64_t> classes, target;
  const int64_t width = s.frames * s.dim;
  for (int64_t i : rows) {
    joints.insert(joints.end(), s.joints.begin() + i * width, s.joints.begin() + (i + 1) * width);
    classes.push_back(s.classes[i]);
    if (!s.features.empty()) {
      features.insert(features.end(), s.features.begin() + i * s.feature_dim,
                      s.features.begin() + (i + 1) * s.feature_dim);
      logits.insert(logits.end(), s.logits.begin() + i * s.num_logits,
                    s.logits.begin() + (i + 1) * s.num_logits);
      target.push_back(s.target[i]);
    }
  }
  const int64_t n = static_cast<int64_t>(rows.size());
  ordered_json meta;
  meta["format"] = kSavedRealFormat;
  meta["format_version"] = 1;
  meta["real"] = r.describe;
  meta["frames"] = s.frames;
  meta["values_per_frame"] = s.dim;
  meta["actors"] = actors;
  meta["length_policy"] = LengthPolicyName(o.length);
  meta["topology"] = r.topology.empty() ? ordered_json(nullptr) : ordered_json(r.topology);
  meta["class_names"] = r.class_names;
  meta["class_source_ids"] = r.class_source_ids;
  meta["classifier_checksum"] =
      classifier_checksum.empty() ? ordered_json(nullptr) : ordered_json(classifier_checksum);
  meta["inputs_real"] = r.json;
  meta["dsag_version"] = version;
  formats::NpzArchive a;
  a["dsag_real_meta"] = formats::NpyArray::FromStrings({1}, {meta.dump()});
  a["joints"] = formats::NpyArray::FromFloat({n, s.frames, s.dim}, joints);
  a["classes"] = formats::NpyArray::FromInt64({n}, classes);
  if (!features.empty()) {
    a["features"] = formats::NpyArray::FromFloat({n, s.feature_dim}, features);
    a["logits"] = formats::NpyArray::FromFloat({n, s.num_logits}, logits);
    a["target"] = formats::NpyArray::FromInt64({n}, target);
  }
  formats::WriteNpz(path, a, /*compressed=*/true);
}

RealSide ReadSavedReal(const std::string& path) {
  return SavedRealFromNpz(formats::ReadNpz(path), path);
}

}  // namespace dsag::metrics
