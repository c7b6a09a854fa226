#include "refine/evaluation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/rotation.h"
#include "refine/single_axis.h"
#include "refine/synthetic.h"

namespace dsag::refine {
namespace {

constexpr double kPi = 3.14159265358979323846;

core::Skeleton Smplh52() { return core::MakeSkeleton(core::Topology::kSmplh52); }

SyntheticTrack CleanTrack(int64_t frames) {
  SyntheticTrackOptions o;
  o.num_frames = frames;
  o.seed = 5;
  return MakeSyntheticTrack(Smplh52(), o);
}

TEST(EvaluationTest, IdenticalMotionHasNoError) {
  const SyntheticTrack t = CleanTrack(30);
  const MotionErrors e = CompareActor(Smplh52(), t.truth, t.truth);
  EXPECT_EQ(e.frames, 30);
  EXPECT_EQ(e.accel_frames, 28);
  EXPECT_EQ(e.finger_joints, 30);
  EXPECT_NEAR(e.mpjpe_mm, 0, 1e-9);
  EXPECT_NEAR(e.accel_error_mm, 0, 1e-9);
  EXPECT_NEAR(e.axis_error_deg, 0, 1e-6);
  // The truth bends each finger joint about one axis: float storage only.
  EXPECT_LT(e.finger_off_axis_deg, 1e-3);
}

TEST(EvaluationTest, PositionErrorsAreRootAlignedMillimetres) {
  const SyntheticTrack t = CleanTrack(20);
  const int J = 52;
  core::ActorMotion shifted = t.truth;
  for (size_t i = 0; i < shifted.joints.size(); i += 3) shifted.joints[i] += 0.5f;  // Every joint.
  EXPECT_NEAR(CompareActor(Smplh52(), shifted, t.truth).mpjpe_mm, 0, 1e-3);
  // One joint 10 mm off in every frame: 10 / J mm on average, no accel error.
  core::ActorMotion one = t.truth;
  for (int f = 0; f < 20; ++f) one.joints[(f * J + 7) * 3 + 1] += 0.010f;
  MotionErrors e = CompareActor(Smplh52(), one, t.truth);
  EXPECT_NEAR(e.mpjpe_mm, 10.0 / J, 1e-3);
  EXPECT_NEAR(e.accel_error_mm, 0, 1e-3);
  // A kick of 10 mm in frame 5 only: second differences -10/+20/-10 mm at
  // frames 4, 5 and 6, over 18 accel frames of 52 joints.
  core::ActorMotion kick = t.truth;
  kick.joints[(5 * J + 7) * 3 + 1] += 0.010f;
  e = CompareActor(Smplh52(), kick, t.truth);
  EXPECT_NEAR(e.mpjpe_mm, 10.0 / (20 * J), 1e-3);
  EXPECT_NEAR(e.accel_error_mm, 40.0 / (18 * J), 1e-3);
}

TEST(EvaluationTest, OnlyFramesValidInBothAndInTheMaskCount) {
  const SyntheticTrack t = CleanTrack(20);
  core::ActorMotion est = t.truth;
  est.valid[3] = 0;
  std::vector<uint8_t> mask(20, 1);
  mask[10] = 0;
  const MotionErrors e = CompareActor(Smplh52(), est, t.truth, mask.data());
  EXPECT_EQ(e.frames, 18);
  // Frames 2..4 and 9..11 lose their accel term: 18 - 6.
  EXPECT_EQ(e.accel_frames, 12);
}

TEST(EvaluationTest, BadSizesThrowInputError) {
  const SyntheticTrack t = CleanTrack(10);
  core::ActorMotion bad = t.truth;
  bad.joints.pop_back();
  EXPECT_THROW(CompareActor(Smplh52(), bad, t.truth), core::InputError);
  bad = t.truth;
  bad.valid.push_back(1);
  EXPECT_THROW(CompareActor(Smplh52(), bad, t.truth), core::InputError);
}

TEST(EvaluationTest, FingerChainsFollowTheParents) {
  const auto chains = FingerChains(Smplh52());
  ASSERT_EQ(chains.size(), 10u);
  EXPECT_EQ(chains[0], (std::array<int, 3>{22, 23, 24}));
  EXPECT_EQ(chains[9], (std::array<int, 3>{49, 50, 51}));
  EXPECT_EQ(FingerChains(core::MakeSkeleton(core::Topology::kSmplx55)).size(), 10u);
  EXPECT_TRUE(FingerChains(core::MakeSkeleton(core::Topology::kSmpl24)).empty());
  // The dsag-release parents break each hand's index finger.
  EXPECT_EQ(
      FingerChains(core::MakeSkeleton(core::Topology::kSmplh52, core::Compat::kDsagRelease)).size(),
      8u);
}

TEST(EvaluationTest, SingleAxisFitRecoversAxisAnglesAndTwist) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.2, -0.3, 0.9).normalized();
  const int T = 40;
  std::vector<double> R(T * 9);
  auto store = [&](int t, const Eigen::Matrix3d& M) {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) R[9 * t + 3 * i + j] = M(i, j);
  };
  for (int t = 0; t < T; ++t)
    store(t, core::AngleAxisToRotationMatrix(Eigen::Vector3d(axis * (0.1 + 0.03 * t))));
  SingleAxisFit fit = FitSingleAxis(R.data(), T, 9, nullptr);
  EXPECT_GT(fit.axis.dot(axis), 1 - 1e-12);
  for (int t = 0; t < T; ++t) EXPECT_NEAR(fit.angles[t], 0.1 + 0.03 * t, 1e-12);
  EXPECT_LT(fit.mean_off_axis_rad, 1e-12);
  // A 5-degree twist about a perpendicular axis, alternating in sign (a
  // wobble no single axis can absorb), is measured as such.
  const Eigen::Vector3d perp = axis.cross(Eigen::Vector3d::UnitX()).normalized();
  for (int t = 0; t < T; ++t) {
    const double sign = t % 2 ? 1.0 : -1.0;
    const Eigen::Matrix3d twist =
        core::AngleAxisToRotationMatrix(Eigen::Vector3d(perp * sign * 5 * kPi / 180));
    store(t, core::AngleAxisToRotationMatrix(Eigen::Vector3d(axis * (0.5 + 0.02 * t))) * twist);
  }
  fit = FitSingleAxis(R.data(), T, 9, nullptr);
  EXPECT_NEAR(fit.mean_off_axis_rad * 180 / kPi, 5.0, 0.3);
  EXPECT_NEAR(fit.angles[0], 0.5, 0.01);
}

TEST(EvaluationTest, AccumulatorWeightsEachTrackByItsFrames) {
  MotionErrors a, b;
  a.frames = 10;
  a.mpjpe_mm = 1;
  b.frames = 30;
  b.mpjpe_mm = 3;
  ErrorAccumulator acc;
  acc.Add(a);
  acc.Add(b);
  const MotionErrors m = acc.Mean();
  EXPECT_EQ(m.frames, 40);
  EXPECT_DOUBLE_EQ(m.mpjpe_mm, 2.5);
  EXPECT_TRUE(std::isnan(m.accel_error_mm));
}

}  // namespace
}  // namespace dsag::refine
