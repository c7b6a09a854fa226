// dsag import --source humanact12: ACTOR's humanact12poses.pkl (prep/import.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "core/canonical.h"
#include "core/error.h"
#include "core/kinematics.h"
#include "core/rotation.h"
#include "formats/pickle_reader.h"
#include "prep/import.h"

namespace dsag::prep {
namespace {

using core::InputError;

// The 12 coarse classes, label order (ACTOR's humanact12_coarse_action_enumerator).
const char* const kHumanAct12Classes[12] = {
    "warm_up", "walk", "run",  "jump", "drink",  "lift_dumbbell", "sit", "eat", "turn steering wheel",
    "phone",   "boxing", "throw"};

class HumanAct12Source : public ImportSource {
 public:
  explicit HumanAct12Source(const ImportOptions& options)
      : options_(options),
        skeleton_(core::MakeSkeleton(core::Topology::kSmpl24)),
        root_(formats::ReadJoblib(options.in), options.in) {
    for (int c = 0; c < 12; ++c) classes_.push_back(ActionClass{c + 1, kHumanAct12Classes[c], 1, false, true, ""});
    const size_t n = root_.Key("poses").size();
    for (const char* key : {"joints3D", "y"}) {
      if (root_.Key(key).size() != n)
        throw InputError(options.in, key,
                         "has " + std::to_string(root_.Key(key).size()) + " entries, 'poses' " +
                             std::to_string(n));
    }
    count_ = static_cast<int64_t>(n);
    up_ = options.up.empty() ? "auto" : options.up;
    if (up_ == "auto") up_ = DetectUp();
    core::RotationToYUp(up_, turn_);
  }

  const core::Skeleton& skeleton() const override { return skeleton_; }
  bool has_rotations() const override { return true; }
  int64_t num_items() const override { return count_; }
  std::string item_name(int64_t i) const override { return Name(i); }
  const std::vector<ActionClass>& classes() const override { return classes_; }
  bool keep_all_classes() const override { return true; }
  std::string rest_description() const override {
    return "read off each sequence's joints3D by inverting FK of its poses";
  }
  std::string up_axis() const override { return up_; }

  ImportedItem Read(int64_t i) const override {
    const size_t k = static_cast<size_t>(i);
    const formats::NpyArray& pose_a = root_.Key("poses").Index(k).Array({-1, 72});
    const int T = static_cast<int>(pose_a.shape[0]);
    const formats::NpyArray& joints_a = root_.Key("joints3D").Index(k).Array({T, 24, 3});
    const int64_t y = root_.Key("y").Index(k).Int();
    ImportedItem item;
    const std::string name = Name(i);
    if (y < 0 || y >= 12) {
      item.rejects.push_back({name, "unknown_class", "y = " + std::to_string(y) + " (HumanAct12 has 0..11)"});
      return item;
    }
    if (T < 1) {
      item.rejects.push_back({name, "no_frames", "0 frames"});
      return item;
    }
    const std::string source = options_.in + ": poses[" + std::to_string(k) + "]";
    std::vector<int> map(24);
    for (int j = 0; j < 24; ++j) map[static_cast<size_t>(j)] = j;
    core::ActorMotion a;
    a.rotations_6d = AxisAngleToSixd(pose_a.ToDouble(), T, 72, map, turn_, source, "poses");
    const std::vector<double> src = joints_a.ToDouble();
    std::vector<float> joints(src.size());
    for (size_t p = 0; p < src.size(); p += 3) {
      double x[3] = {src[p], src[p + 1], src[p + 2]}, q[3];
      for (double v : x)
        if (!std::isfinite(v))
          throw InputError(options_.in, "joints3D[" + std::to_string(k) + "]", "a non-finite value");
      core::RotatePoint(turn_, x, q);
      for (int c = 0; c < 3; ++c) joints[p + c] = static_cast<float>(q[c]);
    }
    // Global rotations (they do not depend on the offsets), then the rest
    // offsets that best explain joints3D under them.
    a.root.assign(static_cast<size_t>(T) * 3, 0.0f);
    std::vector<float> zero(24 * 3, 0.0f), fk(static_cast<size_t>(T) * 24 * 3),
        global(static_cast<size_t>(T) * 24 * 9);
    core::ForwardKinematicsSixd(skeleton_.parents, T, a.rotations_6d.data(), zero.data(), a.root.data(),
                                fk.data(), global.data());
    const std::vector<double> off =
        core::RestOffsetsFromPosedJoints(skeleton_, T, joints.data(), global.data(), nullptr);
    a.rest_offsets.assign(off.begin(), off.end());
    for (int t = 0; t < T; ++t) std::copy_n(joints.begin() + static_cast<int64_t>(t) * 72, 3, a.root.begin() + 3 * t);
    a.valid.assign(static_cast<size_t>(T), 1);
    ComputeJoints(skeleton_, T, &a);
    double error = 0;
    for (size_t p = 0; p < joints.size(); p += 3) {
      const double dx = a.joints[p] - joints[p], dy = a.joints[p + 1] - joints[p + 1],
                   dz = a.joints[p + 2] - joints[p + 2];
      error += std::sqrt(dx * dx + dy * dy + dz * dz);
    }

    core::Sequence s;
    s.name = name;
    s.label = static_cast<int>(y);
    s.num_frames = T;
    s.fps = options_.source_fps > 0 ? options_.source_fps : 20.0;
    s.columns["filter_fk_error_m"] = error / static_cast<double>(joints.size() / 3);
    s.actors.push_back(std::move(a));
    item.sequences.push_back(std::move(s));
    return item;
  }

 private:
  static std::string Name(int64_t i) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "humanact12_%05lld", static_cast<long long>(i));
    return buffer;
  }

  // The up axis most sequences' joints3D vote for.
  std::string DetectUp() const {
    return VoteUpAxis(skeleton_, static_cast<size_t>(count_), [&](size_t i, core::Sequence* s) {
      // A malformed entry does not vote (it becomes a reject when read).
      const formats::UnpickledRef ref = root_.Key("joints3D").Index(i);
      if (ref.kind() != formats::UnpickledValue::Kind::kArray) return false;
      const formats::NpyArray& j = ref.value().array();
      if (j.shape.size() != 3 || j.shape[1] != 24 || j.shape[2] != 3 || !formats::IsNumericDType(j.dtype))
        return false;
      s->num_frames = static_cast<int>(j.shape[0]);
      s->actors.resize(1);
      s->actors[0].joints = j.ToFloat();
      return true;
    }, options_.in, "joints3D");
  }

  ImportOptions options_;
  core::Skeleton skeleton_;
  formats::UnpickledRef root_;
  int64_t count_ = 0;
  std::string up_;
  double turn_[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::vector<ActionClass> classes_;
};

}  // namespace

std::unique_ptr<ImportSource> MakeHumanAct12Source(const ImportOptions& options) {
  return std::make_unique<HumanAct12Source>(options);
}

}  // namespace dsag::prep
