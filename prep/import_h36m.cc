// dsag import --source h36m: Human3.6M as VideoPose3D ships it,
// data_3d_h36m.npz (prep/import.h).
#include <algorithm>
#include <cmath>
#include <map>

#include "core/canonical.h"
#include "core/error.h"
#include "core/rotation.h"
#include "core/text.h"
#include "formats/npy.h"
#include "formats/pickle_reader.h"
#include "prep/import.h"

namespace dsag::prep {
namespace {

using core::InputError;

// The 15 actions, class order (Human3.6M's scenario names as VideoPose3D's
// keys spell them; S1 spells two of them TakingPhoto and WalkingDog).
const char* const kH36mActions[15] = {"Directions", "Discussion", "Eating",   "Greeting",
                                      "Phoning",    "Photo",      "Posing",   "Purchases",
                                      "Sitting",    "SittingDown", "Smoking", "Waiting",
                                      "WalkDog",    "Walking",    "WalkTogether"};

// The class of an action key such as "Walking 1" or "TakingPhoto": -1 when unknown.
int ActionClassOf(std::string action) {
  // A trailing " <digits>" numbers the takes.
  const size_t space = action.rfind(' ');
  if (space != std::string::npos && space + 1 < action.size() &&
      std::all_of(action.begin() + static_cast<int64_t>(space) + 1, action.end(),
                  [](char c) { return c >= '0' && c <= '9'; }))
    action.resize(space);
  if (action == "TakingPhoto") action = "Photo";
  if (action == "WalkingDog") action = "WalkDog";
  for (int c = 0; c < 15; ++c)
    if (action == kH36mActions[c]) return c;
  return -1;
}

class H36mSource : public ImportSource {
 public:
  explicit H36mSource(const ImportOptions& options)
      : options_(options), skeleton_(core::MakeSkeleton(core::Topology::kH36m32)) {
    for (int c = 0; c < 15; ++c) classes_.push_back(ActionClass{c + 1, kH36mActions[c], 1, false, true, ""});
    const std::vector<uint8_t> bytes = formats::ReadFileBytes(options.in);
    std::string member;
    const std::vector<uint8_t> npy =
        formats::ExtractNpzMember(bytes.data(), bytes.size(), options.in, "positions_3d", &member);
    root_ = formats::UnpickledRef(formats::ParseNpyObjectArray(npy.data(), npy.size(), member), member);
    for (const std::string& subject : root_.StringKeys())
      for (const std::string& action : root_.Key(subject).StringKeys()) items_.push_back({subject, action});
    up_ = options.up.empty() ? "auto" : options.up;
    if (up_ == "auto") up_ = DetectUp();
    core::RotationToYUp(up_, turn_);
  }

  const core::Skeleton& skeleton() const override { return skeleton_; }
  bool has_rotations() const override { return false; }
  int64_t num_items() const override { return static_cast<int64_t>(items_.size()); }
  std::string item_name(int64_t i) const override { return Name(i); }
  const std::vector<ActionClass>& classes() const override { return classes_; }
  bool keep_all_classes() const override { return true; }
  std::string up_axis() const override { return up_; }
  std::string rest_description() const override {
    return "positions only: each bone's median length along its mean direction";
  }

  ImportedItem Read(int64_t i) const override {
    const auto& [subject, action] = items_[static_cast<size_t>(i)];
    ImportedItem item;
    const std::string name = Name(i);
    const int label = ActionClassOf(action);
    if (label < 0) {
      item.rejects.push_back({name, "unknown_class",
                              "action '" + core::EscapeInvalidUtf8(action) +
                                  "' is none of Human3.6M's 15 (after removing the take number)"});
      return item;
    }
    int performer = -1;
    if (subject.size() > 1 && subject[0] == 'S' &&
        std::all_of(subject.begin() + 1, subject.end(), [](char c) { return c >= '0' && c <= '9'; }) &&
        subject.size() < 6)
      performer = std::stoi(subject.substr(1));
    const formats::NpyArray& a = root_.Key(subject).Key(action).Array({-1, 32, 3});
    const int T = static_cast<int>(a.shape[0]);
    if (T < 1) {
      item.rejects.push_back({name, "no_frames", "0 frames"});
      return item;
    }
    const std::vector<double> src = a.ToDouble();
    core::ActorMotion m;
    m.joints.resize(src.size());
    for (size_t p = 0; p < src.size(); p += 3) {
      const double x[3] = {src[p], src[p + 1], src[p + 2]};
      if (!std::isfinite(x[0]) || !std::isfinite(x[1]) || !std::isfinite(x[2]))
        throw InputError(root_.source(), "['" + subject + "']['" + action + "']",
                         "frame " + std::to_string(p / 96) + ": a non-finite position");
      double q[3];
      core::RotatePoint(turn_, x, q);
      for (int c = 0; c < 3; ++c) m.joints[p + c] = static_cast<float>(q[c]);
    }
    m.root.resize(static_cast<size_t>(T) * 3);
    for (int t = 0; t < T; ++t) std::copy_n(m.joints.begin() + static_cast<int64_t>(t) * 96, 3, m.root.begin() + 3 * t);
    m.valid.assign(static_cast<size_t>(T), 1);
    m.rest_offsets = RestOffsetsOfPositions(skeleton_, T, m.joints);

    core::Sequence s;
    s.name = name;
    s.label = label;
    s.num_frames = T;
    s.fps = 50.0;  // Human3.6M's mocap rate
    s.performer = performer;
    // The usual protocol: S1, S5, S6, S7, S8 train; S9, S11 test.
    if (performer == 9 || performer == 11) s.splits["cross_subject"] = 1;
    if (performer == 1 || (performer >= 5 && performer <= 8)) s.splits["cross_subject"] = 0;
    s.actors.push_back(std::move(m));
    item.sequences.push_back(std::move(s));
    return item;
  }

 private:
  std::string Name(int64_t i) const {
    const auto& [subject, action] = items_[static_cast<size_t>(i)];
    return core::EscapeInvalidUtf8(subject + "/" + action);
  }

  std::string DetectUp() const {
    return VoteUpAxis(skeleton_, items_.size(), [&](size_t i, core::Sequence* s) {
      const formats::UnpickledRef ref = root_.Key(items_[i].first).Key(items_[i].second);
      if (ref.kind() != formats::UnpickledValue::Kind::kArray) return false;
      const formats::NpyArray& a = ref.value().array();
      if (a.shape.size() != 3 || a.shape[1] != 32 || a.shape[2] != 3 || !formats::IsNumericDType(a.dtype))
        return false;
      s->num_frames = static_cast<int>(a.shape[0]);
      s->actors.resize(1);
      s->actors[0].joints = a.ToFloat();
      return true;
    }, options_.in, "positions_3d");
  }

  ImportOptions options_;
  core::Skeleton skeleton_;
  formats::UnpickledRef root_{formats::UnpickledValue(), ""};
  std::vector<std::pair<std::string, std::string>> items_;
  std::string up_;
  double turn_[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::vector<ActionClass> classes_;
};

}  // namespace

std::unique_ptr<ImportSource> MakeH36mSource(const ImportOptions& options) {
  return std::make_unique<H36mSource>(options);
}

}  // namespace dsag::prep
