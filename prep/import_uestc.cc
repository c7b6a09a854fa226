// dsag import --source uestc: UESTC as ACTOR ships it (prep/import.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "core/canonical.h"
#include "core/error.h"
#include "core/kinematics.h"
#include "core/rest_template.h"
#include "core/rotation.h"
#include "core/text.h"
#include "formats/pickle_reader.h"
#include "prep/import.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;
using core::InputError;

// ACTOR's cross-subject training subjects (src/datasets/uestc.py); the other
// subjects of 1..118 test.
const std::set<int> kTrainSubjects = {1,  2,  6,  12, 13, 16, 21, 24, 28,  29,  30,  31,  33,
                                      35, 39, 41, 42, 45, 47, 50, 52, 54,  55,  57,  59,  61,
                                      63, 64, 67, 69, 70, 71, 73, 77, 81,  84,  86,  87,  88,
                                      90, 91, 93, 96, 99, 102, 103, 104, 107, 108, 112, 113};

std::vector<std::string> ReadLines(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, "", "cannot read (UESTC's info/ files are needed beside the pickle)");
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    lines.push_back(line);
  }
  while (!lines.empty() && lines.back().empty()) lines.pop_back();
  return lines;
}

// a<action>_d<view>_p<subject>_c<side>_color.avi
struct UestcName {
  int action = -1, view = -1, subject = -1, side = -1;
};

bool ParseUestcName(const std::string& name, UestcName* out) {
  int a, d, p, c;
  char tail;
  if (std::sscanf(name.c_str(), "a%d_d%d_p%d_c%d%c", &a, &d, &p, &c, &tail) < 4) return false;
  if (a < 0 || d < 0 || p < 0 || c < 0) return false;
  *out = {a, d, p, c};
  return true;
}

class UestcSource : public ImportSource {
 public:
  explicit UestcSource(const ImportOptions& options)
      : options_(options),
        skeleton_(core::MakeSkeleton(core::Topology::kSmpl24)),
        offsets_(core::RestOffsets(skeleton_)) {
    const fs::path root(options.in);
    std::error_code ec;
    if (!fs::is_directory(root, ec))
      throw core::UsageError("import: --source uestc wants the UESTC folder (vibe_cache_refined.pkl "
                             "and info/), got '" + options.in + "'");
    const std::string pkl = (root / "vibe_cache_refined.pkl").string();
    names_ = ReadLines((root / "info" / "names.txt").string());
    const std::vector<std::string> frames = ReadLines((root / "info" / "num_frames_min.txt").string());
    const std::string classes_path = (root / "info" / "action_classes.txt").string();
    const std::vector<std::string> classes = ReadLines(classes_path);
    if (frames.size() != names_.size())
      throw InputError((root / "info" / "num_frames_min.txt").string(), "",
                       std::to_string(frames.size()) + " lines, names.txt has " +
                           std::to_string(names_.size()));
    for (size_t i = 0; i < frames.size(); ++i) {
      char* end = nullptr;
      const long v = std::strtol(frames[i].c_str(), &end, 10);
      if (frames[i].empty() || *end != '\0' || v < 0 || v > 1000000)
        throw InputError((root / "info" / "num_frames_min.txt").string(), "line " + std::to_string(i + 1),
                         "expected a frame count, found " + core::QuoteForError(frames[i]));
      max_frames_.push_back(static_cast<int>(v));
    }
    for (size_t c = 0; c < classes.size(); ++c) {
      std::string name = classes[c];
      // Lines may carry their index first ("12 punch").
      size_t k = 0;
      while (k < name.size() && name[k] >= '0' && name[k] <= '9') ++k;
      if (k > 0 && k < name.size() && (name[k] == ' ' || name[k] == '\t' || name[k] == ':'))
        name = name.substr(name.find_first_not_of(" \t:", k));
      classes_.push_back(ActionClass{static_cast<int>(c), core::EscapeInvalidUtf8(name), 1, false, true, ""});
    }
    if (classes_.empty()) throw InputError(classes_path, "", "no class names");
    root_ = formats::UnpickledRef(formats::ReadJoblib(pkl), pkl);
    for (const char* key : {"pose", "joints3d"})
      if (root_.Key(key).size() != names_.size())
        throw InputError(pkl, key,
                         "has " + std::to_string(root_.Key(key).size()) + " entries, info/names.txt " +
                             std::to_string(names_.size()));
    has_cam_ = root_.Has("orig_cam") && root_.Key("orig_cam").size() == names_.size();
    up_ = options.up.empty() ? "auto" : options.up;
    if (up_ == "auto") up_ = DetectUp();
    core::RotationToYUp(up_, turn_);
  }

  const core::Skeleton& skeleton() const override { return skeleton_; }
  bool has_rotations() const override { return true; }
  int64_t num_items() const override { return static_cast<int64_t>(names_.size()); }
  std::string item_name(int64_t i) const override { return Name(i); }
  const std::vector<ActionClass>& classes() const override { return classes_; }
  bool keep_all_classes() const override { return true; }
  std::string up_axis() const override { return up_; }
  std::string rest_description() const override {
    return std::string("the built-in smpl24 template (1.70 m)") +
           (has_cam_ ? "; root from VIBE's orig_cam as ACTOR's get_trans_from_vibe"
                     : "; no orig_cam: the root stays at the origin");
  }

  ImportedItem Read(int64_t i) const override {
    const size_t k = static_cast<size_t>(i);
    ImportedItem item;
    const std::string name = Name(i);
    UestcName ids;
    if (!ParseUestcName(names_[k], &ids)) {
      item.rejects.push_back({name, "bad_name", "'" + core::EscapeInvalidUtf8(names_[k]) +
                                                    "' is not a<action>_d<view>_p<subject>_c<side>"});
      return item;
    }
    if (ids.action >= static_cast<int>(classes_.size())) {
      item.rejects.push_back({name, "unknown_class", "action " + std::to_string(ids.action) + " of " +
                                                         std::to_string(classes_.size()) + " classes"});
      return item;
    }
    // ACTOR's view normalisation leaves out view 8 of the second side.
    if (options_.uestc_views == "front" && ids.side != 1 && ids.view == 8) {
      item.rejects.push_back({name, "view_left_out", "view 8 of side 2, which ACTOR's view normalisation leaves out"});
      return item;
    }
    const formats::NpyArray& pose_a = root_.Key("pose").Index(k).Array({-1, 72});
    const int T = std::min(static_cast<int>(pose_a.shape[0]), max_frames_[k]);
    if (T < 1) {
      item.rejects.push_back({name, "no_frames", "0 frames (info/num_frames_min.txt or the poses)"});
      return item;
    }
    std::vector<double> poses = pose_a.ToDouble();
    poses.resize(static_cast<size_t>(T) * 72);
    // The view turn about y of ACTOR (theta = -view pi/4), in the file's own frame.
    double view[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    if (options_.uestc_views == "front" && ids.side != 1) {
      const double aa[3] = {0, -ids.view * 3.14159265358979323846 / 4, 0};
      core::AngleAxisToRotationMatrix(aa, view);
    }
    double root_turn[9];
    core::MultiplyRotations(turn_, view, root_turn);
    std::vector<int> map(24);
    for (int j = 0; j < 24; ++j) map[static_cast<size_t>(j)] = j;
    core::ActorMotion a;
    const std::string source = root_.source() + ": pose[" + std::to_string(k) + "]";
    a.rotations_6d = AxisAngleToSixd(poses, T, 72, map, root_turn, source, "pose");
    a.root.assign(static_cast<size_t>(T) * 3, 0.0f);
    if (has_cam_) {
      const formats::NpyArray& cam_a = root_.Key("orig_cam").Index(k).Array({-1, 4});
      if (cam_a.shape[0] < T)
        throw InputError(root_.source(), "orig_cam[" + std::to_string(k) + "]",
                         "has " + std::to_string(cam_a.shape[0]) + " rows for " + std::to_string(T) + " frames");
      const std::vector<double> cam = cam_a.ToDouble();
      // ACTOR's get_trans_from_vibe(use_z=True): x, y from the camera
      // translation, z = flength / (0.5 img_size s) with flength 500 and
      // img_size 540, all relative to frame 0.
      double first[3] = {0, 0, 0};
      for (int t = 0; t < T; ++t) {
        const double s = cam[4 * t];
        if (!(std::abs(s) > 1e-9) || !std::isfinite(cam[4 * t + 2]) || !std::isfinite(cam[4 * t + 3]))
          throw InputError(root_.source(), "orig_cam[" + std::to_string(k) + "]",
                           "row " + std::to_string(t) + ": a zero or non-finite camera");
        // (ACTOR's height3d / height2d ratio is 1 / (0.5 img_size |s|).)
        double p[3] = {cam[4 * t + 2], cam[4 * t + 3], 500.0 / (0.5 * 540.0 * std::abs(s))};
        if (t == 0) std::copy(p, p + 3, first);
        for (int c = 0; c < 3; ++c) p[c] -= first[c];
        double v[3], q[3];
        core::RotatePoint(view, p, v);
        core::RotatePoint(turn_, v, q);
        for (int c = 0; c < 3; ++c) a.root[3 * t + c] = static_cast<float>(q[c]);
      }
    }
    a.valid.assign(static_cast<size_t>(T), 1);
    a.rest_offsets.assign(offsets_.begin(), offsets_.end());
    ComputeJoints(skeleton_, T, &a);

    core::Sequence s;
    s.name = name;
    s.label = ids.action;
    s.num_frames = T;
    s.fps = options_.source_fps > 0 ? options_.source_fps : 30.0;  // Kinect v2 video
    s.setup = ids.side;
    s.camera = ids.view;
    s.performer = ids.subject;
    s.splits["cross_subject"] = kTrainSubjects.count(ids.subject) ? 0 : 1;
    s.actors.push_back(std::move(a));
    item.sequences.push_back(std::move(s));
    return item;
  }

 private:
  std::string Name(int64_t i) const {
    std::string n = names_[static_cast<size_t>(i)];
    if (n.size() > 4 && n.compare(n.size() - 4, 4, ".avi") == 0) n.resize(n.size() - 4);
    return core::EscapeInvalidUtf8(n);
  }

  // The up axis FK of the poses (template skeleton) votes for, over a sample
  // of sequences.
  std::string DetectUp() const {
    const size_t n = names_.size(), step = std::max<size_t>(1, n / 200);
    std::vector<int> map(24);
    for (int j = 0; j < 24; ++j) map[static_cast<size_t>(j)] = j;
    return VoteUpAxis(skeleton_, (n + step - 1) / step, [&](size_t i, core::Sequence* s) {
      const formats::UnpickledRef ref = root_.Key("pose").Index(i * step);
      if (ref.kind() != formats::UnpickledValue::Kind::kArray) return false;
      const formats::NpyArray& p = ref.value().array();
      if (p.shape.size() != 2 || p.shape[1] != 72 || p.shape[0] < 1) return false;
      s->num_frames = static_cast<int>(std::min<int64_t>(p.shape[0], 64));
      std::vector<double> poses = p.ToDouble();
      poses.resize(static_cast<size_t>(s->num_frames) * 72);
      core::ActorMotion a;
      try {
        a.rotations_6d = AxisAngleToSixd(poses, s->num_frames, 72, map, nullptr, "", "");
      } catch (const InputError&) {
        return false;
      }
      a.root.assign(static_cast<size_t>(s->num_frames) * 3, 0.0f);
      a.rest_offsets.assign(offsets_.begin(), offsets_.end());
      ComputeJoints(skeleton_, s->num_frames, &a);
      s->actors.push_back(std::move(a));
      return true;
    }, root_.source(), "pose");
  }

  ImportOptions options_;
  core::Skeleton skeleton_;
  std::vector<double> offsets_;
  std::vector<std::string> names_;
  std::vector<int> max_frames_;
  formats::UnpickledRef root_{formats::UnpickledValue(), ""};
  bool has_cam_ = false;
  std::string up_;
  double turn_[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::vector<ActionClass> classes_;
};

}  // namespace

std::unique_ptr<ImportSource> MakeUestcSource(const ImportOptions& options) {
  return std::make_unique<UestcSource>(options);
}

}  // namespace dsag::prep
