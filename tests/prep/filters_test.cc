// The filter measurements: hand-made motions with known answers, and the
// synth corpus, whose manifest knows each sequence's view angle, contact and
// closest approach, and whose defects list every planted outlier.
#include "prep/filters.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/error.h"
#include "core/kinematics.h"
#include "core/rest_template.h"
#include "core/rotation.h"
#include "core/skeleton.h"
#include "synth/corpus.h"
#include "tests/synth/detections.h"

namespace dsag::prep {
namespace {

const core::Skeleton& Smplh52() {
  static const core::Skeleton s = core::MakeSkeleton(core::Topology::kSmplh52);
  return s;
}

// T frames of the rest template with the root turned by `yaw(t)` about the
// vertical and the pelvis at root(t); every other joint at rest. Frames are
// the template's (+y up), camera at the origin.
template <typename Yaw, typename Root>
core::ActorMotion Motion(int T, Yaw yaw, Root root) {
  const core::Skeleton& sk = Smplh52();
  const int J = sk.num_joints();
  const std::vector<double> offsets = core::RestOffsets(sk);
  core::ActorMotion m;
  m.valid.assign(T, 1);
  std::vector<double> R(static_cast<size_t>(J) * 9), pos(J * 3);
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < J; ++j) {
      Eigen::Matrix3d L = Eigen::Matrix3d::Identity();
      if (j == 0) L = Eigen::AngleAxisd(yaw(t), Eigen::Vector3d::UnitY()).toRotationMatrix();
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) R[9 * j + 3 * r + c] = L(r, c);
    }
    const Eigen::Vector3d p = root(t);
    core::ForwardKinematicsMatrices(sk.parents, 1, R.data(), offsets.data(), p.data(), pos.data());
    for (int j = 0; j < J; ++j) {
      double s[6];
      core::RotationMatrixToSixd(&R[9 * j], s);
      for (int k = 0; k < 6; ++k) m.rotations_6d.push_back(static_cast<float>(s[k]));
      for (int k = 0; k < 3; ++k) m.joints.push_back(static_cast<float>(pos[3 * j + k]));
    }
    for (int k = 0; k < 3; ++k) m.root.push_back(static_cast<float>(p[k]));
  }
  for (double v : offsets) m.rest_offsets.push_back(static_cast<float>(v));
  return m;
}

core::ActorMotion Standing(int T, double yaw_deg, const Eigen::Vector3d& at) {
  return Motion(
      T, [&](int) { return yaw_deg * M_PI / 180.0; }, [&](int) { return at; });
}

TEST(FacingAngleTest, RestTemplateFacesPlusZ) {
  const Eigen::Vector3d ahead(0.0, 0.0, 3.0);
  // Facing +z, the camera at the origin behind: 180 degrees.
  EXPECT_NEAR(FacingAngleDeg(Smplh52(), Standing(5, 0.0, ahead)), 180.0, 1e-3);
  // Turned round: facing the camera.
  EXPECT_NEAR(FacingAngleDeg(Smplh52(), Standing(5, 180.0, ahead)), 0.0, 1e-3);
  EXPECT_NEAR(FacingAngleDeg(Smplh52(), Standing(5, 90.0, ahead)), 90.0, 1e-3);
  EXPECT_NEAR(FacingAngleDeg(Smplh52(), Standing(5, -150.0, ahead)), 30.0, 1e-3);
  // Off the optical axis, the direction to the camera counts, not the axis.
  EXPECT_NEAR(FacingAngleDeg(Smplh52(), Standing(5, 180.0, Eigen::Vector3d(3.0, 0.0, 3.0))), 45.0,
              1e-3);
}

TEST(FacingAngleTest, MedianIgnoresAMinorityOfTurnedFramesAndInvalidOnes) {
  core::ActorMotion m = Motion(
      9, [](int t) { return (t < 3 ? 90.0 : 180.0) * M_PI / 180.0; },
      [](int) { return Eigen::Vector3d(0, 0, 3); });
  EXPECT_NEAR(FacingAngleDeg(Smplh52(), m), 0.0, 1e-3);
  for (int t = 3; t < 9; ++t) m.valid[t] = 0;
  EXPECT_NEAR(FacingAngleDeg(Smplh52(), m), 90.0, 1e-3);
  for (int t = 0; t < 3; ++t) m.valid[t] = 0;
  EXPECT_TRUE(std::isnan(FacingAngleDeg(Smplh52(), m)));
}

TEST(FiltersTest, WrongArraySizesThrowInputErrorNamingTheField) {
  core::ActorMotion m = Standing(4, 0.0, Eigen::Vector3d(0, 0, 3));
  m.joints.pop_back();
  try {
    FacingAngleDeg(Smplh52(), m);
    FAIL() << "no throw";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.field(), "joints");
  }
  EXPECT_THROW(MinActorDistanceM(m, m, 52, 0.0), core::InputError);
  m = Standing(4, 0.0, Eigen::Vector3d(0, 0, 3));
  m.rotations_6d.resize(10);
  EXPECT_THROW(OutlierFrames(Smplh52(), m, OutlierOptions()), core::InputError);
  m = Standing(4, 0.0, Eigen::Vector3d(0, 0, 3));
  m.root.resize(3);
  EXPECT_THROW(OutlierFrames(Smplh52(), m, OutlierOptions()), core::InputError);
  EXPECT_THROW(MinActorDistanceM(m, m, 52, 1.5), core::UsageError);
  EXPECT_THROW(MinActorDistanceM(m, m, 53, 0.0), core::InputError);
  OutlierOptions bad;
  bad.window = 0;
  EXPECT_NE(bad.Check(), "");
  EXPECT_EQ(OutlierOptions().Check(), "");
  EXPECT_THROW(OutlierFrames(Smplh52(), m, bad), core::UsageError);
}

double ClosestJoints(const core::ActorMotion& a, const core::ActorMotion& b, int t, int J) {
  double best = 1e30;
  for (int i = 0; i < J; ++i)
    for (int j = 0; j < J; ++j) {
      double s = 0;
      for (int k = 0; k < 3; ++k) {
        const double d = a.joints[(t * 52 + i) * 3 + k] - b.joints[(t * 52 + j) * 3 + k];
        s += d * d;
      }
      best = std::min(best, std::sqrt(s));
    }
  return best;
}

TEST(MinActorDistanceTest, ClosestJointsPerSharedFrameThenQuantile) {
  // Two people side by side facing the camera, 2.5 m apart at the pelvis;
  // in frame 2 (one noisy frame of ten) b comes 0.6 m closer.
  auto x = [](int t) { return t == 2 ? 1.9 : 2.5; };
  const core::ActorMotion a = Standing(10, 180.0, Eigen::Vector3d(0, 0, 3));
  const core::ActorMotion b = Motion(
      10, [](int) { return M_PI; }, [&](int t) { return Eigen::Vector3d(x(t), 0, 3); });
  const double normal = ClosestJoints(a, b, 0, 52), close = ClosestJoints(a, b, 2, 52);
  ASSERT_LT(close, normal - 0.3);
  EXPECT_NEAR(MinActorDistanceM(a, b, 52, 0.5), normal, 1e-6);  // Median: a normal frame.
  EXPECT_NEAR(MinActorDistanceM(a, b, 52, 0.0), close, 1e-6);
  // 10 frames: quantile 0.05 sits 0.45 of the way from the first to the second.
  EXPECT_NEAR(MinActorDistanceM(a, b, 52, 0.05), close + 0.45 * (normal - close), 1e-6);
  EXPECT_NEAR(MinActorDistanceM(a, b, 52, 1.0), normal, 1e-6);
  // Only the body joints (no fingers): further apart.
  EXPECT_NEAR(MinActorDistanceM(a, b, 22, 0.5), ClosestJoints(a, b, 0, 22), 1e-6);
  EXPECT_GT(MinActorDistanceM(a, b, 22, 0.5), normal + 0.05);
  // Frames where either is missing do not count.
  core::ActorMotion c = b;
  c.valid[2] = 0;
  EXPECT_NEAR(MinActorDistanceM(a, c, 52, 0.0), normal, 1e-6);
  for (auto& v : c.valid) v = 0;
  EXPECT_TRUE(std::isnan(MinActorDistanceM(a, c, 52, 0.0)));
}

TEST(GapTest, LongestInteriorGapAndObservedFrames) {
  core::ActorMotion m;
  m.valid = {0, 0, 1, 1, 0, 0, 0, 1, 0, 1, 0, 0};
  EXPECT_EQ(LongestGapFrames(m), 3);  // Leading and trailing runs do not count.
  EXPECT_EQ(ObservedFrames(m), 4);
  m.valid = {0, 0, 0};
  EXPECT_EQ(LongestGapFrames(m), 0);
  EXPECT_EQ(ObservedFrames(m), 0);
  m.valid = {1, 1, 1};
  EXPECT_EQ(LongestGapFrames(m), 0);
  EXPECT_EQ(ObservedFrames(m), 3);
}

// A smoothly turning and walking person; frame `bad` has three body joints
// turned 60 degrees (or its root moved), the way a wrong estimate looks.
core::ActorMotion Smooth(int T) {
  return Motion(
      T, [](int t) { return 0.05 * t; }, [](int t) { return Eigen::Vector3d(0.02 * t, 0, 3); });
}

void TurnJoint(core::ActorMotion* m, int t, int j, double deg) {
  float* s = &m->rotations_6d[(static_cast<size_t>(t) * 52 + j) * 6];
  double d[6], R[9], Q[9];
  for (int k = 0; k < 6; ++k) d[k] = s[k];
  core::SixdToRotationMatrix(d, R);
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d(1, 1, 0).normalized())
          .toRotationMatrix();
  double Tm[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) Tm[3 * r + c] = turn(r, c);
  core::MultiplyRotations(R, Tm, Q);
  core::RotationMatrixToSixd(Q, d);
  for (int k = 0; k < 6; ++k) s[k] = static_cast<float>(d[k]);
}

TEST(OutlierTest, FlagsAJumpAwayAndBackButNotSmoothMotionOrItsNeighbours) {
  core::ActorMotion m = Smooth(40);
  const OutlierOptions o;
  for (uint8_t f : OutlierFrames(Smplh52(), m, o)) EXPECT_EQ(f, 0);
  for (int j : {4, 9, 18}) TurnJoint(&m, 12, j, 60.0);
  for (int k = 0; k < 3; ++k) m.root[3 * 30 + k] += k == 2 ? 0.4f : 0.0f;  // Depth jump.
  m.valid[20] = 0;  // A gap is skipped over, not a jump.
  m.valid[21] = 0;
  const std::vector<uint8_t> flags = OutlierFrames(Smplh52(), m, o);
  for (int t = 0; t < 40; ++t) EXPECT_EQ(flags[t], t == 12 || t == 30 ? 1 : 0) << "frame " << t;
  EXPECT_NEAR(OutlierFraction(Smplh52(), m, o), 2.0 / 38.0, 1e-12);
  // One joint alone is below min_joints.
  core::ActorMotion one = Smooth(40);
  TurnJoint(&one, 12, 4, 60.0);
  EXPECT_EQ(OutlierFrames(Smplh52(), one, o)[12], 0);
  // At the first frame only the following neighbours are there to compare.
  core::ActorMotion first = Smooth(40);
  for (int j : {4, 9, 18}) TurnJoint(&first, 0, j, 60.0);
  EXPECT_EQ(OutlierFrames(Smplh52(), first, o)[0], 1);
  EXPECT_EQ(OutlierFrames(Smplh52(), first, o)[1], 0);
}

// ---------------------------------------------------------------------------
// The synth corpus.
// ---------------------------------------------------------------------------

struct Corpus {
  synth::SynthOptions options;
  std::vector<synth::SynthClass> classes;
  std::vector<synth::SynthSequencePlan> plans;
};

Corpus MakeCorpus(int per_class, int seed) {
  Corpus c;
  c.options.corpus.classes = 20;
  c.options.corpus.per_class = per_class;
  c.options.corpus.seed = seed;
  c.classes = synth::MakeSynthClasses(c.options.corpus.classes);
  c.plans = synth::PlanSynthCorpus(c.options, c.classes);
  return c;
}

// The angle the manifest implies for actor 0 of a sequence: the performers'
// facing (view angle + the camera's azimuth, about +y in the world) against
// the direction from the true pelvis to the camera, median over frames. It
// differs from |view_angle_deg| by the camera's elevation and the actor's
// offset from the stage centre.
double ManifestFacingAngleDeg(const synth::SynthSequence& s) {
  const auto& c = s.row.camera_position;
  const double facing =
      (s.row.view_angle_deg + std::atan2(c[0], c[2]) * 180.0 / M_PI) * M_PI / 180.0;
  const Eigen::Vector3d f(std::sin(facing), 0.0, std::cos(facing));
  std::vector<double> angles;
  const core::ActorMotion& a = s.truth.actors[0];
  for (int t = 0; t < s.truth.num_frames; ++t) {
    const Eigen::Vector3d to_camera =
        Eigen::Vector3d(c[0], c[1], c[2]) -
        Eigen::Vector3d(a.root[3 * t], a.root[3 * t + 1], a.root[3 * t + 2]);
    angles.push_back(std::acos(f.dot(to_camera.normalized())) * 180.0 / M_PI);
  }
  std::sort(angles.begin(), angles.end());
  return angles[angles.size() / 2];
}

TEST(FacingAngleSynthTest, MatchesTheManifestViewAngleOfSinglePersonSequences) {
  const Corpus c = MakeCorpus(12, 1);
  int n = 0, side = 0;
  double sum_err = 0.0, max_err = 0.0, max_plain = 0.0;
  for (const synth::SynthSequencePlan& plan : c.plans) {
    const synth::SynthClass& k = c.classes[plan.label];
    if (k.num_actors != 1 || k.motion == synth::SynthMotion::kTurn) continue;  // Turning: no one facing.
    const synth::SynthSequence s = synth::MakeSynthSequence(c.options, c.classes, plan);
    const SynthVideo sv = VideoFromSynth(s.observation, plan.name);
    const core::ActorMotion m = ActorMotionFromSynth(s.observation, sv, 0);
    const double measured = FacingAngleDeg(Smplh52(), m);
    const double expected = ManifestFacingAngleDeg(s);
    const double err = std::abs(measured - expected);
    EXPECT_LT(err, 5.0) << plan.name << " " << k.name << ": measured " << measured << ", expected "
                        << expected << ", manifest view angle " << s.row.view_angle_deg;
    // The plain view angle, within the camera's elevation.
    const double plain = std::abs(measured - std::abs(s.row.view_angle_deg));
    EXPECT_LT(plain, 15.0) << plan.name;
    sum_err += err;
    max_err = std::max(max_err, err);
    max_plain = std::max(max_plain, plain);
    side += std::abs(s.row.view_angle_deg) >= 60.0;
    ++n;
  }
  std::printf(
      "facing angle: %d sequences (%d side views), |error| mean %.2f max %.2f deg; "
      "against |view_angle_deg| max %.2f deg\n",
      n, side, sum_err / n, max_err, max_plain);
  EXPECT_GE(n, 150);
  EXPECT_GE(side, 30);
  EXPECT_LT(sum_err / n, 2.0);
}

TEST(PairFacingAngleTest, SideBySideIsZeroOneBehindTheOtherNinety) {
  // Camera at the origin looking along +z (any axes: only directions count).
  const auto left = Standing(5, 90.0, Eigen::Vector3d(-0.6, 0.0, 3.0));
  const auto right = Standing(5, -90.0, Eigen::Vector3d(0.6, 0.0, 3.0));
  EXPECT_NEAR(PairFacingAngleDeg(Smplh52(), left, right), 0.0, 1e-3);
  EXPECT_NEAR(PairFacingAngleDeg(Smplh52(), right, left), 0.0, 1e-3);
  const auto front = Standing(5, 0.0, Eigen::Vector3d(0.0, 0.0, 2.5));
  const auto back = Standing(5, 0.0, Eigen::Vector3d(0.0, 0.0, 4.0));
  EXPECT_NEAR(PairFacingAngleDeg(Smplh52(), front, back), 90.0, 1e-3);
  // Turned by 30 degrees about the vertical through their midpoint.
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  const auto a = Standing(5, 0.0, Eigen::Vector3d(-0.6 * c, 0.0, 3.0 - 0.6 * s));
  const auto b = Standing(5, 0.0, Eigen::Vector3d(0.6 * c, 0.0, 3.0 + 0.6 * s));
  EXPECT_NEAR(PairFacingAngleDeg(Smplh52(), a, b), 30.0, 1e-3);
}

TEST(PairFacingAngleSynthTest, FindsTheSideViewsOfTwoPersonScenes) {
  // The synth corpus lays two-person scenes out across the stage's forward
  // direction, so a scene is a side view when that direction is 60 degrees
  // or more from the camera, whatever the actors' own facing.
  const Corpus c = MakeCorpus(12, 3);
  int n = 0, agree = 0;
  for (const synth::SynthSequencePlan& plan : c.plans) {
    if (c.classes[plan.label].num_actors != 2) continue;
    const synth::SynthSequence s = synth::MakeSynthSequence(c.options, c.classes, plan);
    const SynthVideo sv = VideoFromSynth(s.observation, plan.name);
    const double measured =
        PairFacingAngleDeg(Smplh52(), ActorMotionFromSynth(s.observation, sv, 0),
                           ActorMotionFromSynth(s.observation, sv, 1));
    const bool side = std::abs(s.row.view_angle_deg) >= 60.0;
    agree += (measured > 60.0) == side;
    ++n;
  }
  std::printf("pair facing: %d of %d two-person sequences agree with the manifest\n", agree, n);
  EXPECT_GE(n, 60);
  EXPECT_GE(agree, n * 95 / 100);
}

TEST(MinActorDistanceSynthTest, SeparatesContactFromNoContactClasses) {
  const Corpus c = MakeCorpus(12, 2);
  int contact = 0, apart = 0;
  double max_contact = 0.0, min_apart = 1e30, max_error = 0.0;
  for (const synth::SynthSequencePlan& plan : c.plans) {
    if (c.classes[plan.label].num_actors != 2) continue;
    const synth::SynthSequence s = synth::MakeSynthSequence(c.options, c.classes, plan);
    // The clean truth (world frame) gives the manifest's value exactly.
    const double truth = MinActorDistanceM(s.truth.actors[0], s.truth.actors[1], 52, 0.0);
    EXPECT_NEAR(truth, s.row.min_actor_distance_m, 1e-4) << plan.name;
    // The estimates (camera frame, noisy, with outliers and gaps), robustly.
    const SynthVideo sv = VideoFromSynth(s.observation, plan.name);
    const core::ActorMotion a = ActorMotionFromSynth(s.observation, sv, 0);
    const core::ActorMotion b = ActorMotionFromSynth(s.observation, sv, 1);
    const double measured = MinActorDistanceM(a, b, 52, 0.05);
    // Each actor's depth has its own noise (6 cm sd), so at a low quantile
    // the estimates come closer than the truth by up to ~2 sd of the
    // difference.
    EXPECT_NEAR(measured, truth, 0.25) << plan.name;
    max_error = std::max(max_error, std::abs(measured - truth));
    if (s.row.contact) {
      ++contact;
      max_contact = std::max(max_contact, measured);
    } else {
      ++apart;
      min_apart = std::min(min_apart, measured);
    }
  }
  std::printf(
      "min actor distance (q = 0.05): contact max %.3f m (%d), no contact min %.3f m "
      "(%d), max |measured - truth| %.3f m\n",
      max_contact, contact, min_apart, apart, max_error);
  EXPECT_GE(contact, 20);
  EXPECT_GE(apart, 40);
  EXPECT_LT(max_contact, 0.10);
  EXPECT_GT(min_apart, 0.15);
}

void ScoreOutliers(double outlier_rate, int seed) {
  Corpus c = MakeCorpus(6, seed);
  c.options.corruption.outlier_rate = outlier_rate;
  const OutlierOptions o;
  int64_t planted = 0, flagged = 0, hits = 0, frames = 0;
  for (const synth::SynthSequencePlan& plan : c.plans) {
    const synth::SynthSequence s = synth::MakeSynthSequence(c.options, c.classes, plan);
    const SynthVideo sv = VideoFromSynth(s.observation, plan.name);
    for (int p = 0; p < s.row.actors; ++p) {
      const core::ActorMotion m = ActorMotionFromSynth(s.observation, sv, p);
      const std::vector<uint8_t> flags = OutlierFrames(Smplh52(), m, o);
      std::vector<uint8_t> truth(m.valid.size(), 0);
      for (size_t i = 0; i < sv.person.size(); ++i)
        if (sv.person[i] == p && sv.outlier[i]) truth[sv.video.detections[i].frame] = 1;
      for (size_t t = 0; t < flags.size(); ++t) {
        planted += truth[t];
        flagged += flags[t];
        hits += truth[t] && flags[t];
        EXPECT_FALSE(flags[t] && !m.valid[t]);
      }
      frames += ObservedFrames(m);
    }
  }
  const double precision = static_cast<double>(hits) / flagged;
  const double recall = static_cast<double>(hits) / planted;
  std::printf(
      "outliers at rate %.3f: %lld frames, %lld planted, %lld flagged, precision %.4f, "
      "recall %.4f\n",
      outlier_rate, static_cast<long long>(frames), static_cast<long long>(planted),
      static_cast<long long>(flagged), precision, recall);
  EXPECT_GE(planted, 50);
  EXPECT_GE(precision, 0.9);
  EXPECT_GE(recall, 0.9);
  const double planted_fraction = static_cast<double>(planted) / frames;
  const double measured_fraction = static_cast<double>(flagged) / frames;
  EXPECT_NEAR(measured_fraction, planted_fraction, 0.1 * planted_fraction);
}

TEST(OutlierSynthTest, FlaggedFramesAreThePlantedOutliersAtTheDefaultRate) {
  ScoreOutliers(0.01, 3);
}

TEST(OutlierSynthTest, FlaggedFramesAreThePlantedOutliersWhenTheyAreFrequent) {
  ScoreOutliers(0.05, 4);
}

TEST(OutlierSynthTest, FractionPerSequenceIsCloseToThePlantedOne) {
  Corpus c = MakeCorpus(3, 6);
  c.options.corruption.outlier_rate = 0.03;
  int checked = 0;
  for (const synth::SynthSequencePlan& plan : c.plans) {
    const synth::SynthSequence s = synth::MakeSynthSequence(c.options, c.classes, plan);
    const SynthVideo sv = VideoFromSynth(s.observation, plan.name);
    const core::ActorMotion m = ActorMotionFromSynth(s.observation, sv, 0);
    int planted = 0;
    for (const synth::SynthDefect& d : s.observation.defects)
      planted += d.kind == "outlier" && d.person == 0;
    const double expected = static_cast<double>(planted) / ObservedFrames(m);
    // Within two frames' worth of the planted fraction.
    EXPECT_NEAR(OutlierFraction(Smplh52(), m, OutlierOptions()), expected, 2.0 / ObservedFrames(m))
        << plan.name;
    ++checked;
  }
  EXPECT_EQ(checked, 60);
}

}  // namespace
}  // namespace dsag::prep
