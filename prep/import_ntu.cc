// dsag import --source ntu-kinect: NTU RGB+D's .skeleton files (prep/import.h).
#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "core/text.h"
#include "prep/import.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;

// NTU RGB+D 60's cross-view protocol: cameras 2 and 3 train, camera 1 tests.
constexpr char kCrossView[] = "cross_view";

class NtuKinectSource : public ImportSource {
 public:
  explicit NtuKinectSource(const ImportOptions& options)
      : options_(options), skeleton_(core::MakeSkeleton(core::Topology::kNtu25)) {
    ListInputs(options.in, ".skeleton", &root_, &files_);
    for (const ActionClass& c : options.ntu_classes.classes) {
      classes_.push_back(c);
      classes_.back().keep = true;
    }
  }

  const core::Skeleton& skeleton() const override { return skeleton_; }
  bool has_rotations() const override { return false; }
  int64_t num_items() const override { return static_cast<int64_t>(files_.size()); }
  std::string item_name(int64_t i) const override { return files_[static_cast<size_t>(i)]; }
  const std::vector<ActionClass>& classes() const override { return classes_; }
  bool keep_all_classes() const override { return false; }
  std::string up_axis() const override { return "y"; }
  std::string rest_description() const override {
    return "positions only: each bone's median length along its mean direction";
  }

  ImportedItem Read(int64_t i) const override {
    const std::string& file = files_[static_cast<size_t>(i)];
    const std::string path = (fs::path(root_) / file).string();
    std::string name = fs::path(file).stem().string();
    ImportedItem item;
    auto reject = [&](const std::string& reason, const std::string& detail) {
      item.rejects.push_back({core::EscapeInvalidUtf8(name), reason, detail});
      return item;
    };
    const std::optional<NtuName> ids = ParseNtuName(name);
    if (!ids)
      return reject("bad_name", file + ": not an NTU name SsssCcccPpppRrrrAaaa");
    name = FormatNtuName(*ids);  // "S001C001P001R001A001", whatever followed it
    int label = -1;
    for (size_t c = 0; c < classes_.size(); ++c)
      if (classes_[c].source_id == ids->action) label = static_cast<int>(c);
    if (label < 0)
      return reject("unknown_class",
                    "action A" + std::to_string(ids->action) + " is not in the class table");
    const int actors = std::max(1, classes_[static_cast<size_t>(label)].actors);

    const KinectSkeletonFile kinect = ReadKinectSkeleton(path);
    if (kinect.frames.empty()) return reject("no_frames", file + " holds no frame");
    const BodySelection chosen = SelectBodies(kinect, actors, options_.bodies);
    if (chosen.bodies.empty()) return reject("no_body", file + ": no body is tracked in any frame");
    if (static_cast<int>(chosen.bodies.size()) < actors) {
      return reject("missing_actor",
                    "the class has " + std::to_string(actors) + " actors; " +
                        std::to_string(chosen.tracked_bodies) + " body id(s) tracked, " +
                        std::to_string(chosen.short_bodies) + " of them in fewer than " +
                        std::to_string(options_.bodies.min_body_frames) + " frames");
    }

    // The frames where a chosen body is tracked; the others are dropped.
    std::vector<int> frames;
    for (const SelectedBody& b : chosen.bodies) frames.insert(frames.end(), b.frames.begin(), b.frames.end());
    std::sort(frames.begin(), frames.end());
    frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
    const int T = static_cast<int>(frames.size());
    const int J = kKinectJoints;

    core::Sequence s;
    s.name = name;
    s.label = label;
    s.num_frames = T;
    s.fps = 30.0;  // Kinect v2
    s.setup = ids->setup;
    s.camera = ids->camera;
    s.performer = ids->performer;
    s.replication = ids->replication;
    s.splits = NtuSplits(ids->setup, ids->performer, {"cross_subject", "cross_setup"});
    s.splits[kCrossView] = ids->camera == 1 ? 1 : 0;
    for (const SelectedBody& b : chosen.bodies) {
      core::ActorMotion a;
      a.joints.assign(static_cast<size_t>(T) * J * 3, 0.0f);
      a.valid.assign(static_cast<size_t>(T), 0);
      // Kinect camera space (+x the sensor's left, +z into the scene) turned
      // 180 degrees about y: x right, y up, z towards the camera (prep's frame).
      std::vector<float> own(b.xyz.size());
      for (size_t k = 0; k < b.xyz.size(); k += 3) {
        own[k] = -b.xyz[k];
        own[k + 1] = b.xyz[k + 1];
        own[k + 2] = -b.xyz[k + 2];
      }
      // Each output frame takes the body's frame at or before it (or its
      // first), valid only where the body is tracked.
      size_t next = 0;
      for (int t = 0; t < T; ++t) {
        while (next + 1 < b.frames.size() && b.frames[next + 1] <= frames[static_cast<size_t>(t)]) ++next;
        const bool here = b.frames[next] == frames[static_cast<size_t>(t)];
        a.valid[static_cast<size_t>(t)] = here ? 1 : 0;
        std::copy_n(own.begin() + static_cast<int64_t>(next) * J * 3, J * 3,
                    a.joints.begin() + static_cast<int64_t>(t) * J * 3);
      }
      a.root.resize(static_cast<size_t>(T) * 3);
      for (int t = 0; t < T; ++t)
        std::copy_n(a.joints.begin() + static_cast<int64_t>(t) * J * 3, 3, a.root.begin() + 3 * t);
      a.rest_offsets = RestOffsetsOfPositions(skeleton_, static_cast<int>(b.frames.size()), own);
      s.actors.push_back(std::move(a));
    }
    item.sequences.push_back(std::move(s));
    return item;
  }

 private:
  ImportOptions options_;
  core::Skeleton skeleton_;
  std::string root_;
  std::vector<std::string> files_;
  std::vector<ActionClass> classes_;
};

}  // namespace

std::unique_ptr<ImportSource> MakeNtuKinectSource(const ImportOptions& options) {
  return std::make_unique<NtuKinectSource>(options);
}

}  // namespace dsag::prep
