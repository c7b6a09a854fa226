// The camera and the estimator-like corruption: every planted defect is where
// the list says, and nothing else is changed.
#include "synth/corruption.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <set>
#include <vector>

#include "core/error.h"

namespace dsag::prep {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kDeg = M_PI / 180.0;

synth::SynthCorruptionOptions NoCorruption() {
  synth::SynthCorruptionOptions o;
  o.body_rotation_sigma_deg = 0;
  o.finger_rotation_sigma_deg = 0;
  o.finger_twist_probability = 0;
  o.root_sigma_m = 0;
  o.root_depth_sigma_m = 0;
  o.outlier_rate = 0;
  o.gap_probability = 0;
  o.spurious_probability = 0;
  o.hand_swap_probability = 0;
  o.shuffle_detections = false;
  return o;
}

std::vector<synth::SynthActorMotion> Actors(synth::SynthMotion motion, int frames = 100) {
  for (const synth::SynthClass& c : synth::MakeSynthClasses(20)) {
    if (c.motion != motion) continue;
    synth::SynthPerformance p;
    p.num_frames = frames;
    p.stage_yaw_rad = 0.2;
    return synth::PerformSynthClass(c, p);
  }
  throw std::runtime_error("no such class");
}

synth::SynthCamera Camera() {
  synth::SynthCameraOptions options;
  synth::SynthCamera cam = synth::MakeSynthCamera(45.0, 3.5, 1.2, options);
  cam.view_angle_deg = -45.0;
  return cam;
}

Matrix3d M3(const double* r) {
  Matrix3d m;
  for (int i = 0; i < 9; ++i) m(i / 3, i % 3) = r[i];
  return m;
}
Matrix3d M3(const float* r) {
  Matrix3d m;
  for (int i = 0; i < 9; ++i) m(i / 3, i % 3) = r[i];
  return m;
}

Matrix3d Truth(const synth::SynthActorMotion& m, int t, int j) {
  return M3(&m.rotations[(static_cast<size_t>(t) * 52 + j) * 9]);
}

// Detections of person p by frame.
std::map<int, const synth::SynthDetection*> ByFrame(const synth::SynthObservation& obs, int person) {
  std::map<int, const synth::SynthDetection*> out;
  for (const synth::SynthDetection& d : obs.detections)
    if (d.person == person) out[d.frame] = &d;
  return out;
}

double Angle(const Matrix3d& a, const Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

TEST(SynthCameraTest, LooksAtTheStageWithOpenCvAxes) {
  const synth::SynthCamera cam = Camera();
  const Matrix3d R = M3(cam.camera_from_world.data());
  EXPECT_NEAR((R * R.transpose() - Matrix3d::Identity()).norm(), 0, 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  const Vector3d C(cam.position[0], cam.position[1], cam.position[2]);
  const Vector3d target = R * (Vector3d(0, 1, 0) - C);
  EXPECT_NEAR(target.x(), 0, 1e-9);
  EXPECT_NEAR(target.y(), 0, 1e-9);
  EXPECT_GT(target.z(), 3.0);
  // World up is image up: camera y points down.
  EXPECT_LT((R * Vector3d(0, 1, 0)).y(), -0.9);
  const double p[3] = {0, 0, 2};
  const auto px = ProjectToImage(cam, p);
  EXPECT_DOUBLE_EQ(px[0], 960);
  EXPECT_DOUBLE_EQ(px[1], 540);
}

TEST(SynthCorruptionTest, WithoutCorruptionEstimatesAreTheTruthInCameraAxes) {
  const auto actors = Actors(synth::SynthMotion::kHandshake, 60);
  const synth::SynthCamera cam = Camera();
  const synth::SynthObservation obs = synth::ObserveSynthSequence(actors, cam, 30.0, NoCorruption(), 60.0, 1);
  ASSERT_EQ(obs.detections.size(), 120u);
  EXPECT_TRUE(obs.defects.empty());
  ASSERT_EQ(obs.people.size(), 2u);
  const Matrix3d Rcw = M3(cam.camera_from_world.data());
  const Vector3d C(cam.position[0], cam.position[1], cam.position[2]);
  for (const synth::SynthDetection& d : obs.detections) {
    const synth::SynthActorMotion& m = actors[d.person];
    EXPECT_NEAR((M3(&d.rotations[0]) - Rcw * Truth(m, d.frame, 0)).norm(), 0, 1e-5);
    for (int j = 1; j < 52; ++j) {
      const int x = synth::SmplxFromSmplh52(j);
      EXPECT_NEAR((M3(&d.rotations[9 * x]) - Truth(m, d.frame, j)).norm(), 0, 1e-5);
    }
    for (int x : {22, 23, 24})
      EXPECT_NEAR((M3(&d.rotations[9 * x]) - Matrix3d::Identity()).norm(), 0, 0);
    const Vector3d root(m.root[3 * d.frame], m.root[3 * d.frame + 1], m.root[3 * d.frame + 2]);
    const Vector3d expected = Rcw * (root - C);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(d.transl[k], expected[k], 1e-12);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(d.joints[k], 0.0f);  // Pelvis at the origin.
  }
  // In actor order without shuffling.
  EXPECT_EQ(obs.detections[0].person, 0);
  EXPECT_EQ(obs.detections[1].person, 1);
}

TEST(SynthCorruptionTest, GapsRemoveExactlyTheListedFrames) {
  synth::SynthCorruptionOptions o = NoCorruption();
  o.gap_probability = 1.0;
  o.gap_max_count = 2;
  const auto actors = Actors(synth::SynthMotion::kWalkForward, 120);
  for (uint64_t seed = 0; seed < 5; ++seed) {
    const synth::SynthObservation obs = synth::ObserveSynthSequence(actors, Camera(), 30.0, o, 60.0, seed);
    std::set<int> missing;
    int gaps = 0;
    for (const synth::SynthDefect& d : obs.defects) {
      ASSERT_EQ(d.kind, "gap");
      ++gaps;
      EXPECT_GE(d.last_frame - d.first_frame + 1, o.gap_min_frames);
      EXPECT_LE(d.last_frame - d.first_frame + 1, o.gap_max_frames);
      EXPECT_GT(d.first_frame, 0);
      EXPECT_LT(d.last_frame, 119);
      for (int t = d.first_frame; t <= d.last_frame; ++t) missing.insert(t);
    }
    EXPECT_GE(gaps, 1);
    const auto seen = ByFrame(obs, 0);
    for (int t = 0; t < 120; ++t) EXPECT_EQ(seen.count(t) == 0, missing.count(t) == 1) << t;
  }
}

TEST(SynthCorruptionTest, OutliersAreListedAndFarOff) {
  synth::SynthCorruptionOptions o = NoCorruption();
  o.outlier_rate = 0.1;
  const auto actors = Actors(synth::SynthMotion::kSquat, 200);
  const synth::SynthObservation obs = synth::ObserveSynthSequence(actors, Camera(), 30.0, o, 60.0, 3);
  std::set<int> listed;
  for (const synth::SynthDefect& d : obs.defects) {
    ASSERT_EQ(d.kind, "outlier");
    listed.insert(d.first_frame);
  }
  EXPECT_GT(listed.size(), 8u);
  EXPECT_LT(listed.size(), 35u);
  for (const auto& [t, d] : ByFrame(obs, 0)) {
    EXPECT_EQ(d->outlier, listed.count(t) == 1);
    double worst = 0;
    for (int j = 1; j < 22; ++j)
      worst = std::max(worst, Angle(M3(&d->rotations[9 * j]), Truth(actors[0], t, j)));
    if (listed.count(t))
      EXPECT_GT(worst, 30 * kDeg) << t;
    else
      EXPECT_LT(worst, 1e-5) << t;
  }
}

TEST(SynthCorruptionTest, HandSwapsExchangeTheMirroredFingersOfTheListedFrames) {
  synth::SynthCorruptionOptions o = NoCorruption();
  o.hand_swap_probability = 1.0;
  const auto actors = Actors(synth::SynthMotion::kPinch, 120);  // Only the right hand pinches.
  const synth::SynthObservation obs = synth::ObserveSynthSequence(actors, Camera(), 30.0, o, 60.0, 5);
  ASSERT_EQ(obs.defects.size(), 1u);
  const synth::SynthDefect& swap = obs.defects[0];
  ASSERT_EQ(swap.kind, "hand_swap");
  Matrix3d M = Matrix3d::Identity();
  M(0, 0) = -1;
  for (const auto& [t, d] : ByFrame(obs, 0)) {
    const bool in = t >= swap.first_frame && t <= swap.last_frame;
    for (int k = 0; k < 15; ++k) {
      const Matrix3d left = M3(&d->rotations[9 * (25 + k)]);
      const Matrix3d expected =
          in ? M * Truth(actors[0], t, 37 + k) * M : Truth(actors[0], t, 22 + k);
      EXPECT_NEAR((left - expected).norm(), 0, 1e-5) << t;
    }
  }
}

TEST(SynthCorruptionTest, FingerTwistTurnsFingersOffTheirBendingAxis) {
  synth::SynthCorruptionOptions o = NoCorruption();
  o.finger_twist_probability = 1.0;
  o.finger_twist_deg = 20.0;
  const auto actors = Actors(synth::SynthMotion::kFist, 120);
  const synth::SynthObservation obs = synth::ObserveSynthSequence(actors, Camera(), 30.0, o, 60.0, 9);
  ASSERT_EQ(obs.defects.size(), 1u);
  EXPECT_EQ(obs.defects[0].kind, "finger_twist");
  EXPECT_GE(obs.defects[0].value, 10.0);
  EXPECT_LE(obs.defects[0].value, 20.0);
  double worst = 0;
  for (const auto& [t, d] : ByFrame(obs, 0)) {
    for (int j = 22; j < 52; ++j)
      worst = std::max(worst,
                       Angle(M3(&d->rotations[9 * synth::SmplxFromSmplh52(j)]), Truth(actors[0], t, j)));
    for (int j = 1; j < 22; ++j)
      EXPECT_LT(Angle(M3(&d->rotations[9 * j]), Truth(actors[0], t, j)), 1e-5);
  }
  EXPECT_GT(worst, 8 * kDeg);
  EXPECT_LT(worst, 20.5 * kDeg);
}

TEST(SynthCorruptionTest, RootNoiseIsLargestAlongTheOpticalAxis) {
  synth::SynthCorruptionOptions o = NoCorruption();
  o.root_sigma_m = 0.01;
  o.root_depth_sigma_m = 0.06;
  const auto actors = Actors(synth::SynthMotion::kSquat, 300);
  const synth::SynthCamera cam = Camera();
  const synth::SynthObservation clean = synth::ObserveSynthSequence(actors, cam, 30.0, NoCorruption(), 60.0, 2);
  const synth::SynthObservation noisy = synth::ObserveSynthSequence(actors, cam, 30.0, o, 60.0, 2);
  ASSERT_EQ(clean.detections.size(), noisy.detections.size());
  double ss[3] = {0, 0, 0};
  for (size_t i = 0; i < clean.detections.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      const double e = noisy.detections[i].transl[k] - clean.detections[i].transl[k];
      ss[k] += e * e;
    }
  const double n = static_cast<double>(clean.detections.size());
  EXPECT_NEAR(std::sqrt(ss[0] / n), 0.01, 0.002);
  EXPECT_NEAR(std::sqrt(ss[1] / n), 0.01, 0.002);
  EXPECT_NEAR(std::sqrt(ss[2] / n), 0.06, 0.01);
}

TEST(SynthCorruptionTest, BodyNoiseHasTheConfiguredSpread) {
  synth::SynthCorruptionOptions o = NoCorruption();
  o.body_rotation_sigma_deg = 3.0;
  o.finger_rotation_sigma_deg = 6.0;
  const auto actors = Actors(synth::SynthMotion::kArmWave, 200);
  const synth::SynthObservation obs = synth::ObserveSynthSequence(actors, Camera(), 30.0, o, 60.0, 4);
  double body = 0, finger = 0;
  int nb = 0, nf = 0;
  for (const auto& [t, d] : ByFrame(obs, 0)) {
    for (int j = 1; j < 52; ++j) {
      const double a = Angle(M3(&d->rotations[9 * synth::SmplxFromSmplh52(j)]), Truth(actors[0], t, j));
      (j < 22 ? body : finger) += a * a;
      ++(j < 22 ? nb : nf);
    }
  }
  // The angle of a rotation with three independent N(0, s) components has
  // mean square 3 s^2.
  EXPECT_NEAR(std::sqrt(body / nb / 3) / kDeg, 3.0, 0.2);
  EXPECT_NEAR(std::sqrt(finger / nf / 3) / kDeg, 6.0, 0.4);
}

TEST(SynthCorruptionTest, BystanderStandsBehindThePerformersForTheListedFrames) {
  synth::SynthCorruptionOptions o = NoCorruption();
  o.spurious_probability = 1.0;
  o.shuffle_detections = true;
  const auto actors = Actors(synth::SynthMotion::kSquat, 150);
  const synth::SynthObservation obs = synth::ObserveSynthSequence(actors, Camera(), 30.0, o, 60.0, 11);
  ASSERT_EQ(obs.people.size(), 2u);
  EXPECT_TRUE(obs.people[1].bystander);
  ASSERT_EQ(obs.defects.size(), 1u);
  const synth::SynthDefect& s = obs.defects[0];
  EXPECT_EQ(s.kind, "spurious");
  EXPECT_EQ(s.person, 1);
  EXPECT_GE(s.last_frame - s.first_frame + 1, o.spurious_min_frames);
  const auto actor = ByFrame(obs, 0);
  const auto bystander = ByFrame(obs, 1);
  EXPECT_EQ(actor.size(), 150u);
  EXPECT_EQ(static_cast<int>(bystander.size()), s.last_frame - s.first_frame + 1);
  for (const auto& [t, d] : bystander) {
    EXPECT_GE(t, s.first_frame);
    EXPECT_LE(t, s.last_frame);
    EXPECT_GT(d->transl[2], actor.at(t)->transl[2] + 1.0);
  }
  // Frames are in order; within a frame the detector order is random.
  int swapped = 0;
  for (size_t i = 1; i < obs.detections.size(); ++i) {
    EXPECT_LE(obs.detections[i - 1].frame, obs.detections[i].frame);
    if (obs.detections[i - 1].frame == obs.detections[i].frame && obs.detections[i - 1].person == 1)
      ++swapped;
  }
  EXPECT_GT(swapped, 0);
}

TEST(SynthCorruptionTest, SideViewsAreListedFromTheViewAngle) {
  const auto actors = Actors(synth::SynthMotion::kSquat, 40);
  synth::SynthCamera cam = Camera();
  cam.view_angle_deg = -88.0;
  const synth::SynthObservation side = synth::ObserveSynthSequence(actors, cam, 30.0, NoCorruption(), 60.0, 1);
  ASSERT_EQ(side.defects.size(), 1u);
  EXPECT_EQ(side.defects[0].kind, "side_view");
  EXPECT_EQ(side.defects[0].person, -1);
  EXPECT_EQ(side.defects[0].last_frame, 39);
  EXPECT_DOUBLE_EQ(side.defects[0].value, -88.0);
  cam.view_angle_deg = 45.0;
  EXPECT_TRUE(synth::ObserveSynthSequence(actors, cam, 30.0, NoCorruption(), 60.0, 1).defects.empty());
}

TEST(SynthCorruptionTest, SameSeedSameEstimatesOtherSeedOthers) {
  const auto actors = Actors(synth::SynthMotion::kHandshake, 80);
  const synth::SynthCorruptionOptions o;  // Defaults: everything on.
  const synth::SynthObservation a = synth::ObserveSynthSequence(actors, Camera(), 30.0, o, 60.0, 42);
  const synth::SynthObservation b = synth::ObserveSynthSequence(actors, Camera(), 30.0, o, 60.0, 42);
  const synth::SynthObservation c = synth::ObserveSynthSequence(actors, Camera(), 30.0, o, 60.0, 43);
  ASSERT_EQ(a.detections.size(), b.detections.size());
  for (size_t i = 0; i < a.detections.size(); ++i) {
    EXPECT_EQ(a.detections[i].rotations, b.detections[i].rotations);
    EXPECT_EQ(a.detections[i].transl, b.detections[i].transl);
  }
  EXPECT_NE(a.detections[0].rotations, c.detections[0].rotations);
}

TEST(SynthCorruptionTest, RejectsInvalidOptions) {
  synth::SynthCorruptionOptions o;
  o.gap_min_frames = 5;
  o.gap_max_frames = 2;
  EXPECT_NE(o.Check(), "");
  EXPECT_THROW(synth::ObserveSynthSequence(Actors(synth::SynthMotion::kSquat, 20), Camera(), 30.0, o, 60.0, 1),
               core::UsageError);
  o = synth::SynthCorruptionOptions();
  o.outlier_rate = 1.5;
  EXPECT_NE(o.Check(), "");
  synth::SynthCameraOptions c;
  c.facing_camera = {4};
  EXPECT_NE(c.Check(), "");
}

}  // namespace
}  // namespace dsag::prep
