// The class catalogue and the clean motion of the synthetic corpus.
#include "synth/actions.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/kinematics.h"
#include "core/skeleton.h"

namespace dsag::synth {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using namespace smplh52;

Matrix3d RotationAt(const synth::SynthActorMotion& m, int t, int j) {
  Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      R(r, c) = m.rotations[(static_cast<size_t>(t) * kNumJoints + j) * 9 + 3 * r + c];
  return R;
}

// World joint positions of every frame (T*52*3).
std::vector<double> Joints(const synth::SynthActorMotion& m) {
  const core::Skeleton sk = core::MakeSkeleton(core::Topology::kSmplh52);
  const int T = static_cast<int>(m.root.size() / 3);
  std::vector<double> out(static_cast<size_t>(T) * kNumJoints * 3);
  core::ForwardKinematicsMatrices(sk.parents, T, m.rotations.data(), m.rest_offsets.data(),
                                  m.root.data(), out.data());
  return out;
}

Vector3d JointOf(const std::vector<double>& joints, int t, int j) {
  const size_t i = (static_cast<size_t>(t) * kNumJoints + j) * 3;
  return {joints[i], joints[i + 1], joints[i + 2]};
}

const synth::SynthClass& ClassByMotion(const std::vector<synth::SynthClass>& classes, synth::SynthMotion motion) {
  for (const synth::SynthClass& c : classes)
    if (c.motion == motion) return c;
  throw std::runtime_error("no class with that motion");
}

synth::SynthPerformance Performance(int frames, double yaw = 0.3) {
  synth::SynthPerformance p;
  p.num_frames = frames;
  p.stage_yaw_rad = yaw;
  p.heights_m[0] = 1.75;
  p.heights_m[1] = 1.62;
  return p;
}

TEST(SynthClassesTest, FirstTwentyCoverEveryFamilyWithNtuIds) {
  const std::vector<synth::SynthClass> classes = synth::MakeSynthClasses(20);
  ASSERT_EQ(classes.size(), 20u);
  std::set<std::string> names;
  std::set<int> ids;
  std::set<synth::SynthMotion> motions;
  int pairs = 0, contact = 0;
  for (const synth::SynthClass& c : classes) {
    names.insert(c.name);
    ids.insert(c.source_id);
    motions.insert(c.motion);
    const bool pair_id = (c.source_id >= 50 && c.source_id <= 60) || c.source_id >= 106;
    EXPECT_EQ(pair_id, c.num_actors == 2) << c.name << " A" << c.source_id;
    pairs += c.num_actors == 2;
    contact += c.contact;
    EXPECT_GE(c.duration_s, 1.0);
  }
  EXPECT_EQ(names.size(), 20u);
  EXPECT_EQ(ids.size(), 20u);
  EXPECT_EQ(pairs, 6);
  EXPECT_EQ(contact, 2);
  for (synth::SynthMotion m :
       {synth::SynthMotion::kFist, synth::SynthMotion::kPoint, synth::SynthMotion::kCount, synth::SynthMotion::kSpread,
        synth::SynthMotion::kPinch, synth::SynthMotion::kWalkForward, synth::SynthMotion::kWalkBack, synth::SynthMotion::kTurn,
        synth::SynthMotion::kSidestep, synth::SynthMotion::kHandshake, synth::SynthMotion::kPush})
    EXPECT_TRUE(motions.count(m)) << synth::SynthMotionName(m);
  // The two-person motions take the NTU class they imitate.
  EXPECT_EQ(ClassByMotion(classes, synth::SynthMotion::kHandshake).source_id, 58);
  EXPECT_EQ(ClassByMotion(classes, synth::SynthMotion::kApproach).source_id, 59);
  EXPECT_EQ(ClassByMotion(classes, synth::SynthMotion::kSideBySide).source_id, 116);
}

TEST(SynthClassesTest, HundredTwentyClassesUseEveryNtuIdOnce) {
  const std::vector<synth::SynthClass> classes = synth::MakeSynthClasses(120);
  std::set<int> ids;
  std::set<std::string> names;
  for (const synth::SynthClass& c : classes) {
    ids.insert(c.source_id);
    names.insert(c.name);
    const bool pair_id = (c.source_id >= 50 && c.source_id <= 60) || c.source_id >= 106;
    EXPECT_EQ(pair_id, c.num_actors == 2) << c.name;
  }
  EXPECT_EQ(ids.size(), 120u);
  EXPECT_EQ(*ids.begin(), 1);
  EXPECT_EQ(*ids.rbegin(), 120);
  EXPECT_EQ(names.size(), 120u);
  // The catalogue is a fixed function of the class index.
  const std::vector<synth::SynthClass> again = synth::MakeSynthClasses(25);
  for (int c = 0; c < 25; ++c) {
    EXPECT_EQ(again[c].name, classes[c].name);
    EXPECT_EQ(again[c].frequency_hz, classes[c].frequency_hz);
  }
}

TEST(SynthClassesTest, RejectsCountsOutsideOneTo120) {
  EXPECT_THROW(synth::MakeSynthClasses(0), core::UsageError);
  EXPECT_THROW(synth::MakeSynthClasses(121), core::UsageError);
}

TEST(SynthActionsTest, EveryRotationIsProperAndEveryActorStands) {
  for (const synth::SynthClass& c : synth::MakeSynthClasses(20)) {
    const auto actors = synth::PerformSynthClass(c, Performance(90));
    ASSERT_EQ(static_cast<int>(actors.size()), c.num_actors) << c.name;
    for (const synth::SynthActorMotion& m : actors) {
      ASSERT_EQ(m.rotations.size(), 90u * kNumJoints * 9);
      for (int t = 0; t < 90; t += 7)
        for (int j = 0; j < kNumJoints; ++j) {
          const Matrix3d R = RotationAt(m, t, j);
          EXPECT_NEAR((R.transpose() * R - Matrix3d::Identity()).norm(), 0.0, 1e-9);
          EXPECT_NEAR(R.determinant(), 1.0, 1e-9);
        }
      // Feet stay near the floor, the head well above it.
      const std::vector<double> joints = Joints(m);
      double lowest = 1e9;
      for (int t = 0; t < 90; ++t) {
        lowest = std::min(
            {lowest, JointOf(joints, t, kLeftFoot).y(), JointOf(joints, t, kRightFoot).y()});
        EXPECT_GT(JointOf(joints, t, kHead).y(), 1.0) << c.name << " frame " << t;
      }
      EXPECT_NEAR(lowest, 0.0, 0.12) << c.name;
    }
  }
}

TEST(SynthActionsTest, FingerJointsBendAboutOneFixedAxisPerSequence) {
  for (synth::SynthMotion motion : {synth::SynthMotion::kFist, synth::SynthMotion::kCount, synth::SynthMotion::kSpread,
                             synth::SynthMotion::kPinch, synth::SynthMotion::kPoint}) {
    const std::vector<synth::SynthClass> classes = synth::MakeSynthClasses(20);
    const synth::SynthClass& c = ClassByMotion(classes, motion);
    const synth::SynthActorMotion m = synth::PerformSynthClass(c, Performance(120))[0];
    int moving_joints = 0;
    for (int j = kLeftHandFirst; j < kNumJoints; ++j) {
      Vector3d first_axis = Vector3d::Zero();
      double min_angle = 1e9, max_angle = -1e9;
      for (int t = 0; t < 120; ++t) {
        const Eigen::AngleAxisd aa(RotationAt(m, t, j));
        if (aa.angle() < 2e-2) continue;
        // Angles are signed along one axis: compare axes up to sign.
        if (first_axis.isZero()) first_axis = aa.axis();
        EXPECT_GT(std::abs(aa.axis().dot(first_axis)), 1.0 - 1e-9)
            << synth::SynthMotionName(motion) << " joint " << j << " frame " << t;
        const double signed_angle = aa.angle() * (aa.axis().dot(first_axis) > 0 ? 1 : -1);
        min_angle = std::min(min_angle, signed_angle);
        max_angle = std::max(max_angle, signed_angle);
      }
      if (max_angle - min_angle > 0.3) ++moving_joints;
    }
    EXPECT_GE(moving_joints, 3) << synth::SynthMotionName(motion);
  }
}

TEST(SynthActionsTest, PinchBringsTheThumbToTheIndexFingerAndFistDoesNot) {
  // smplh52's right hand: index1..3 at kRightHandFirst, thumb1..3 at + 12;
  // the skeleton has no tips, so the distal joints (index3, thumb3) stand in.
  const int index3 = kRightHandFirst + 2, thumb3 = kRightHandFirst + 14;
  for (int n : {20, 40}) {  // two class tables: other axis tilts
    const std::vector<synth::SynthClass> classes = synth::MakeSynthClasses(n);
    for (synth::SynthMotion motion : {synth::SynthMotion::kPinch, synth::SynthMotion::kFist}) {
      const synth::SynthClass& c = ClassByMotion(classes, motion);
      const std::vector<double> j = Joints(synth::PerformSynthClass(c, Performance(150))[0]);
      double closest = 1e9, widest = 0;
      for (int t = 0; t < 150; ++t) {
        const double d = (JointOf(j, t, index3) - JointOf(j, t, thumb3)).norm();
        closest = std::min(closest, d);
        widest = std::max(widest, d);
      }
      if (motion == synth::SynthMotion::kPinch) {
        EXPECT_LT(closest, 0.025) << c.name << " tilt " << c.axis_tilt_rad;
        EXPECT_GT(widest, 0.06) << c.name;
      } else {
        EXPECT_GT(closest, 0.03) << c.name;  // a fist folds the thumb under, not onto the index
      }
    }
  }
}

TEST(SynthActionsTest, RightHandMirrorsTheLeftWhenBothHandsAct) {
  const std::vector<synth::SynthClass> classes = synth::MakeSynthClasses(20);
  const synth::SynthClass& c = ClassByMotion(classes, synth::SynthMotion::kSpread);
  ASSERT_EQ(c.side, 2);
  const synth::SynthActorMotion m = synth::PerformSynthClass(c, Performance(60))[0];
  Matrix3d M = Matrix3d::Identity();
  M(0, 0) = -1;
  for (int t = 0; t < 60; t += 5)
    for (int k = 0; k < 15; ++k)
      EXPECT_NEAR(
          (M * RotationAt(m, t, kLeftHandFirst + k) * M - RotationAt(m, t, kRightHandFirst + k))
              .norm(),
          0.0, 1e-12);
}

TEST(SynthActionsTest, WalkingMovesAlongTheFacingDirection) {
  const auto classes = synth::MakeSynthClasses(20);
  const double yaw = 0.7;
  const Vector3d forward(std::sin(yaw), 0, std::cos(yaw));
  for (synth::SynthMotion motion : {synth::SynthMotion::kWalkForward, synth::SynthMotion::kWalkBack}) {
    const synth::SynthActorMotion m =
        synth::PerformSynthClass(ClassByMotion(classes, motion), Performance(120, yaw))[0];
    const Vector3d start(m.root[0], 0, m.root[2]);
    const Vector3d end(m.root[3 * 119], 0, m.root[3 * 119 + 2]);
    const double along = (end - start).dot(forward);
    const double across = (end - start).norm() - std::abs(along);
    if (motion == synth::SynthMotion::kWalkForward) {
      EXPECT_GT(along, 1.0);
    } else {
      EXPECT_LT(along, -0.6);  // Backwards: shorter steps.
    }
    EXPECT_LT(across, 0.05);
    // The path is centred on the stage.
    EXPECT_NEAR((start + end).norm(), 0.0, 0.05);
  }
}

TEST(SynthActionsTest, TurnChangesTheHeadingByMoreThanNinetyDegrees) {
  const std::vector<synth::SynthClass> classes = synth::MakeSynthClasses(20);
  const synth::SynthClass& c = ClassByMotion(classes, synth::SynthMotion::kTurn);
  const synth::SynthActorMotion m = synth::PerformSynthClass(c, Performance(120))[0];
  const Vector3d f0 = RotationAt(m, 0, kPelvis) * Vector3d::UnitZ();
  const Vector3d f1 = RotationAt(m, 119, kPelvis) * Vector3d::UnitZ();
  EXPECT_LT(f0.dot(f1), std::cos(M_PI / 2 * 0.95));
}

// Closest approach of two joint sets over the sequence.
double ClosestApproach(const std::vector<double>& a, const std::vector<int>& ja,
                       const std::vector<double>& b, const std::vector<int>& jb, int T) {
  double best = 1e9;
  for (int t = 0; t < T; ++t)
    for (int i : ja)
      for (int j : jb) best = std::min(best, (JointOf(a, t, i) - JointOf(b, t, j)).norm());
  return best;
}

TEST(SynthActionsTest, ContactClassesTouchAndTheOthersKeepTheirDistance) {
  const auto classes = synth::MakeSynthClasses(20);
  std::vector<int> all(kNumJoints);
  for (int j = 0; j < kNumJoints; ++j) all[j] = j;
  for (const synth::SynthClass& c : classes) {
    if (c.num_actors != 2) continue;
    const auto actors = synth::PerformSynthClass(c, Performance(150));
    const double d = ClosestApproach(Joints(actors[0]), all, Joints(actors[1]), all, 150);
    if (c.contact)
      EXPECT_LT(d, 0.15) << c.name;
    else
      EXPECT_GT(d, 0.3) << c.name;
  }
  // A handshake joins the right hands.
  const auto shake =
      synth::PerformSynthClass(ClassByMotion(classes, synth::SynthMotion::kHandshake), Performance(150));
  EXPECT_LT(ClosestApproach(Joints(shake[0]), {kRightHandFirst + 3}, Joints(shake[1]),
                            {kRightHandFirst + 3}, 150),
            0.08);
}

TEST(SynthActionsTest, BystanderStandsWhereItIsPut) {
  const synth::SynthActorMotion m = synth::PerformBystander(40, 30.0, 1.8, 2.0, -3.0, 1.0, 7);
  for (int t = 0; t < 40; ++t) {
    EXPECT_NEAR(m.root[3 * t], 2.0, 0.05);
    EXPECT_NEAR(m.root[3 * t + 2], -3.0, 1e-9);
  }
  EXPECT_EQ(m.height_m, 1.8);
}

TEST(SynthActionsTest, RejectsUnusablePerformances) {
  const synth::SynthClass c = synth::MakeSynthClasses(1)[0];
  synth::SynthPerformance p = Performance(1);
  EXPECT_THROW(synth::PerformSynthClass(c, p), core::UsageError);
  p = Performance(30);
  p.heights_m[0] = 0.1;
  EXPECT_THROW(synth::PerformSynthClass(c, p), core::UsageError);
  p = Performance(30);
  p.start_pose[0] = {1.0, 2.0};
  EXPECT_THROW(synth::PerformSynthClass(c, p), core::UsageError);
}

}  // namespace
}  // namespace dsag::synth
