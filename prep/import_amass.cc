// dsag import --source amass: AMASS .npz files, SMPL+H and SMPL-X releases
// (prep/import.h).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>

#include "core/canonical.h"
#include "core/error.h"
#include "core/rest_template.h"
#include "core/rotation.h"
#include "core/text.h"
#include "formats/npy.h"
#include "prep/babel.h"
#include "prep/body_model.h"
#include "prep/import.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;
using core::InputError;
using core::UsageError;

// A file's path relative to --in without ".npz", the key manifests use.
std::string StripNpz(std::string path) {
  if (path.size() >= 4 && path.compare(path.size() - 4, 4, ".npz") == 0) path.resize(path.size() - 4);
  return path;
}

std::optional<formats::NpyArray> OptionalMember(const std::vector<uint8_t>& bytes,
                                                const std::vector<std::string>& keys,
                                                const std::string& source, const std::string& key) {
  if (std::find(keys.begin(), keys.end(), key) == keys.end()) return std::nullopt;
  return formats::ParseNpzMember(bytes.data(), bytes.size(), source, key);
}

double Scalar(const formats::NpyArray& a, const std::string& source, const std::string& key) {
  if (a.size() != 1 || !formats::IsNumericDType(a.dtype))
    throw InputError(source, key, "expected one number, found shape " + formats::ShapeRepr(a.shape));
  return a.ToDouble()[0];
}

class AmassSource : public ImportSource {
 public:
  explicit AmassSource(const ImportOptions& options)
      : options_(options),
        skeleton_(core::MakeSkeleton(options.topology == "smplx55" ? core::Topology::kSmplx55
                                                                    : core::Topology::kSmplh52)) {
    ListInputs(options.in, ".npz", &root_, &files_);
    const std::string up = options.up.empty() ? "z" : options.up;
    if (up == "auto")
      throw UsageError("import: --up auto is not offered for amass (AMASS is z up; give the axis)");
    up_ = up;
    core::RotationToYUp(up_, turn_);
    if (!options.body_model.empty()) {
      model_ = LoadBodyModel(options.body_model);
      if (skeleton_.topology == core::Topology::kSmplx55 && model_->num_joints != 55)
        throw UsageError("import: --topology smplx55 needs an SMPL-X body model (55 joints); " +
                         options.body_model + " has " + std::to_string(model_->num_joints));
      rest_ = "betas of each file with the body model " + options.body_model;
    } else {
      template_offsets_ = core::RestOffsets(skeleton_);
      rest_ = "the built-in template (1.70 m; the files' betas are not used)";
    }
    if (!options.labels.empty()) {
      LoadBabel(options.labels);
    } else if (options.manifest.empty()) {
      classes_.push_back(ActionClass{0, "unlabelled", 1, false, true, "no labels given"});
    } else {
      LoadManifest(options.manifest);
    }
  }

  const core::Skeleton& skeleton() const override { return skeleton_; }
  bool has_rotations() const override { return true; }
  int64_t num_items() const override { return static_cast<int64_t>(files_.size()); }
  std::string item_name(int64_t i) const override { return files_[static_cast<size_t>(i)]; }
  const std::vector<ActionClass>& classes() const override { return classes_; }
  bool keep_all_classes() const override {
    return !options_.manifest.empty() || !options_.labels.empty();
  }
  std::string rest_description() const override { return rest_; }
  std::vector<core::Reject> listing_rejects() const override { return listing_rejects_; }
  std::string up_axis() const override { return up_; }

  ImportedItem Read(int64_t i) const override {
    const std::string& file = files_[static_cast<size_t>(i)];
    const std::string path = (fs::path(root_) / file).string();
    const std::string key = StripNpz(file);
    ImportedItem item;
    auto reject = [&](const std::string& reason, const std::string& detail) {
      item.rejects.push_back({core::EscapeInvalidUtf8(key), reason, detail});
      return item;
    };
    const ManifestEntry* entry = nullptr;
    if (!options_.manifest.empty()) {
      const auto it = manifest_.find(key);
      if (it == manifest_.end())
        return reject("not_in_manifest", file + " is not listed in " + options_.manifest);
      entry = &it->second;
    }

    const std::vector<size_t>* babel = nullptr;
    if (!options_.labels.empty()) {
      const auto it = babel_by_key_.find(key);
      if (it == babel_by_key_.end())
        return reject("not_in_babel", file + " has no entry in " + options_.labels);
      babel = &it->second;
    }

    const std::vector<uint8_t> bytes = formats::ReadFileBytes(path);
    const std::vector<std::string> keys = formats::ListNpzKeys(bytes.data(), bytes.size(), path);
    const std::optional<formats::NpyArray> poses_a = OptionalMember(bytes, keys, path, "poses");
    // AMASS folders hold per-subject shape.npz files (betas, gender): not motion.
    if (!poses_a) return reject("no_poses", file + " has no 'poses' (a shape file?)");
    if (poses_a->shape.size() != 2 || (poses_a->shape[1] != 156 && poses_a->shape[1] != 165))
      throw InputError(path, "poses",
                       "expected (T, 156) (SMPL+H) or (T, 165) (SMPL-X), found " +
                           formats::ShapeRepr(poses_a->shape));
    const int row = static_cast<int>(poses_a->shape[1]);
    const bool smplx = row == 165;
    const int T = static_cast<int>(poses_a->shape[0]);
    if (T < 1) return reject("no_frames", file + " has 0 frames");
    if (skeleton_.topology == core::Topology::kSmplx55 && !smplx)
      return reject("wrong_release",
                    file + " is SMPL+H (no jaw or eyes); --topology smplx55 needs SMPL-X files");
    const std::optional<formats::NpyArray> trans_a = OptionalMember(bytes, keys, path, "trans");
    if (!trans_a) throw InputError(path, "trans", "missing (the root translation, (T, 3))");
    if (trans_a->shape != std::vector<int64_t>{T, 3})
      throw InputError(path, "trans", "expected (" + std::to_string(T) + ", 3), found " +
                                          formats::ShapeRepr(trans_a->shape));
    std::optional<formats::NpyArray> rate = OptionalMember(bytes, keys, path, "mocap_framerate");
    std::string rate_key = "mocap_framerate";
    if (!rate) {
      rate = OptionalMember(bytes, keys, path, "mocap_frame_rate");
      rate_key = "mocap_frame_rate";
    }
    if (!rate) throw InputError(path, "mocap_framerate", "missing (nor mocap_frame_rate)");
    const double fps = Scalar(*rate, path, rate_key);
    if (!(fps > 0 && fps <= 1000))
      throw InputError(path, rate_key, "expected a rate in (0, 1000], found " + std::to_string(fps));

    // Rest skeleton and the pelvis's rest position (SMPL's root rotates about it).
    std::vector<float> offsets;
    double pelvis[3] = {0, 0, 0};
    if (model_) {
      const std::optional<formats::NpyArray> betas_a = OptionalMember(bytes, keys, path, "betas");
      const std::vector<double> betas = betas_a ? betas_a->ToDouble() : std::vector<double>();
      for (double b : betas)
        if (!std::isfinite(b)) throw InputError(path, "betas", "a non-finite value");
      const std::vector<double> joints =
          RestJointsFromBetas(*model_, betas.data(), static_cast<int>(betas.size()));
      std::copy_n(joints.begin(), 3, pelvis);
      std::vector<double> off;
      if (skeleton_.topology == core::Topology::kSmplx55) {
        off.assign(55 * 3, 0.0);
        for (int j = 1; j < 55; ++j)
          for (int c = 0; c < 3; ++c) off[3 * j + c] = joints[3 * j + c] - joints[3 * skeleton_.parents[j] + c];
      } else {
        off = RestOffsetsFromBetas(*model_, betas.data(), static_cast<int>(betas.size()));
      }
      offsets.assign(off.begin(), off.end());
    } else {
      offsets.assign(template_offsets_.begin(), template_offsets_.end());
    }

    std::vector<int> map(static_cast<size_t>(skeleton_.num_joints()));
    for (int j = 0; j < skeleton_.num_joints(); ++j)
      map[static_cast<size_t>(j)] =
          smplx && skeleton_.topology == core::Topology::kSmplh52 ? core::Smplh52FromSmplx55()[j] : j;
    core::ActorMotion a;
    a.rotations_6d = AxisAngleToSixd(poses_a->ToDouble(), T, row, map, turn_, path, "poses");
    const std::vector<double> trans = trans_a->ToDouble();
    a.root.resize(static_cast<size_t>(T) * 3);
    for (int t = 0; t < T; ++t) {
      double p[3], q[3];
      for (int c = 0; c < 3; ++c) {
        p[c] = trans[3 * t + c] + pelvis[c];
        if (!std::isfinite(p[c]))
          throw InputError(path, "trans", "frame " + std::to_string(t) + ": a non-finite value");
      }
      core::RotatePoint(turn_, p, q);
      for (int c = 0; c < 3; ++c) a.root[3 * t + c] = static_cast<float>(q[c]);
    }
    a.valid.assign(static_cast<size_t>(T), 1);
    a.rest_offsets = std::move(offsets);
    ComputeJoints(skeleton_, T, &a);

    core::Sequence s;
    s.name = entry ? entry->name : core::EscapeInvalidUtf8(key);
    s.label = entry ? class_of_entry_.at(entry->line) : 0;
    s.num_frames = T;
    s.fps = fps;
    if (entry) {
      s.setup = entry->setup;
      s.camera = entry->camera;
      s.performer = entry->performer;
      s.replication = entry->replication;
      s.splits = entry->splits;
    }
    s.actors.push_back(std::move(a));
    if (babel) {
      CutBabelClips(s, key, *babel, &item);
    } else {
      item.sequences.push_back(std::move(s));
    }
    return item;
  }

 private:
  // One clip per (segment, category) of each BABEL entry of the file, as
  // BABEL's action-recognition data generation cuts them (frames
  // [floor(fps start_t), floor(fps end_t)), without its 5-second chunks).
  void CutBabelClips(const core::Sequence& whole, const std::string& key,
                     const std::vector<size_t>& entries, ImportedItem* item) const {
    const int J = skeleton_.num_joints();
    for (size_t e : entries) {
      const BabelEntry& entry = babel_[e];
      for (size_t k = 0; k < entry.segments.size(); ++k) {
        const BabelSegment& seg = entry.segments[k];
        const int start = static_cast<int>(std::floor(whole.fps * seg.start_t));
        const int end = std::min(whole.num_frames, static_cast<int>(std::floor(whole.fps * seg.end_t)));
        for (const std::string& cat : seg.act_cats) {
          const std::string name = core::EscapeInvalidUtf8(key + "/" + entry.sid + "/" + std::to_string(k) + "/" + cat);
          const auto label = class_of_category_.find(cat);
          if (label == class_of_category_.end()) {
            item->rejects.push_back({name, "class_not_kept",
                                     "category '" + core::EscapeInvalidUtf8(cat) + "' is not in " +
                                         options_.babel_classes});
            continue;
          }
          if (end <= start) {
            item->rejects.push_back({name, "empty_segment",
                                     "segment " + std::to_string(seg.start_t) + "-" + std::to_string(seg.end_t) +
                                         " s holds no frame of the " + std::to_string(whole.num_frames) +
                                         " at " + std::to_string(whole.fps) + " fps"});
            continue;
          }
          core::Sequence clip;
          clip.name = name;
          clip.label = label->second;
          clip.num_frames = end - start;
          clip.fps = whole.fps;
          clip.splits["babel"] = entry.split;
          const core::ActorMotion& a = whole.actors[0];
          core::ActorMotion c;
          c.rotations_6d.assign(a.rotations_6d.begin() + static_cast<int64_t>(start) * J * 6,
                                a.rotations_6d.begin() + static_cast<int64_t>(end) * J * 6);
          c.joints.assign(a.joints.begin() + static_cast<int64_t>(start) * J * 3,
                          a.joints.begin() + static_cast<int64_t>(end) * J * 3);
          c.root.assign(a.root.begin() + 3 * start, a.root.begin() + 3 * end);
          c.valid.assign(a.valid.begin() + start, a.valid.begin() + end);
          c.rest_offsets = a.rest_offsets;
          clip.actors.push_back(std::move(c));
          item->sequences.push_back(std::move(clip));
        }
      }
    }
  }

  void LoadBabel(const std::string& folder) {
    babel_ = ReadBabelFolder(folder);
    const size_t n = options_.babel_classes == "babel60" ? 60 : options_.babel_classes == "babel120" ? 120 : 150;
    const std::vector<std::string>& cats = BabelActionCategories();
    for (size_t c = 0; c < n; ++c) {
      classes_.push_back(ActionClass{static_cast<int>(c), cats[c], 1, false, true, ""});
      class_of_category_[cats[c]] = static_cast<int>(c);
    }
    // BABEL's feat_p names the file under the AMASS root ("KIT/KIT/4/x.npz");
    // archives unpacked one level flatter ("KIT/4/x.npz") match too.
    std::map<std::string, bool> have;
    for (const std::string& f : files_) have[StripNpz(f)] = true;
    for (size_t e = 0; e < babel_.size(); ++e) {
      const std::string full = StripNpz(babel_[e].feat_p);
      const size_t slash = full.find('/');
      const std::string flat = slash == std::string::npos ? full : full.substr(slash + 1);
      const std::string key = have.count(full) ? full : have.count(flat) ? flat : "";
      if (key.empty()) {
        listing_rejects_.push_back({babel_[e].sid, "missing_input",
                                    "BABEL entry " + babel_[e].sid + ": no " + babel_[e].feat_p + " under " +
                                        options_.in});
        continue;
      }
      babel_by_key_[key].push_back(e);
    }
  }


  void LoadManifest(const std::string& path) {
    const std::vector<ManifestEntry> entries = ReadManifest(path);
    // Classes in the manifest's order of first appearance, or by source id
    // when every row gives one.
    bool all_ids = !entries.empty();
    for (const ManifestEntry& e : entries) all_ids = all_ids && e.source_id >= 0;
    std::map<std::string, int> by_name;
    std::map<int, std::string> by_id;
    for (const ManifestEntry& e : entries) {
      const std::string name = e.class_name.empty() ? "class " + std::to_string(e.source_id) : e.class_name;
      if (all_ids) {
        const auto [it, added] = by_id.emplace(e.source_id, name);
        if (!added && it->second != name)
          throw InputError(path, "line " + std::to_string(e.line),
                           "source_id " + std::to_string(e.source_id) + " is '" + it->second +
                               "' on an earlier line and '" + name + "' here");
      } else if (!by_name.count(name)) {
        by_name.emplace(name, static_cast<int>(classes_.size()));
        classes_.push_back(ActionClass{e.source_id, name, 1, false, true, ""});
      }
    }
    if (all_ids)
      for (const auto& [id, name] : by_id) classes_.push_back(ActionClass{id, name, 1, false, true, ""});
    for (const ManifestEntry& e : entries) {
      const std::string name = e.class_name.empty() ? "class " + std::to_string(e.source_id) : e.class_name;
      int label = -1;
      for (size_t c = 0; c < classes_.size(); ++c)
        if (all_ids ? classes_[c].source_id == e.source_id : classes_[c].name == name)
          label = static_cast<int>(c);
      class_of_entry_[e.line] = label;
      const std::string key = StripNpz(e.folder);
      if (!manifest_.emplace(key, e).second)
        throw InputError(path, "line " + std::to_string(e.line), "'" + e.folder + "' is listed twice");
    }
    // Rows naming no file of --in are rejects, not silently dropped.
    std::map<std::string, bool> have;
    for (const std::string& f : files_) have[StripNpz(f)] = true;
    for (const auto& [key, e] : manifest_)
      if (!have.count(key))
        listing_rejects_.push_back({core::EscapeInvalidUtf8(e.name), "missing_input",
                                    path + " line " + std::to_string(e.line) + ": no " + key +
                                        ".npz under " + options_.in});
  }

  ImportOptions options_;
  core::Skeleton skeleton_;
  std::string root_;
  std::vector<std::string> files_;
  std::string up_;
  double turn_[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::optional<BodyModel> model_;
  std::vector<double> template_offsets_;
  std::string rest_;
  std::vector<ActionClass> classes_;
  std::map<std::string, ManifestEntry> manifest_;  // by path without .npz
  std::map<int, int> class_of_entry_;              // manifest line -> class index
  std::vector<BabelEntry> babel_;
  std::map<std::string, std::vector<size_t>> babel_by_key_;  // file key -> entries
  std::map<std::string, int> class_of_category_;
  std::vector<core::Reject> listing_rejects_;
};

}  // namespace

std::unique_ptr<ImportSource> MakeAmassSource(const ImportOptions& options) {
  return std::make_unique<AmassSource>(options);
}

}  // namespace dsag::prep
