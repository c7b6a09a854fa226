#include "classifier/input.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include "core/skeleton.h"

namespace dsag::classifier {
namespace {

// (frames, actors, J, 3) where joint j of actor p at frame t is
// (t + 100 p, j, 0.5 t).
std::vector<float> Ramp(int frames, int actors, int joints) {
  std::vector<float> v;
  for (int t = 0; t < frames; ++t)
    for (int p = 0; p < actors; ++p)
      for (int j = 0; j < joints; ++j) {
        v.push_back(t + 100.0f * p);
        v.push_back(static_cast<float>(j));
        v.push_back(0.5f * t);
      }
  return v;
}

float Sample(const std::vector<float>& s, const InputTransform& tr, int v, int c, int t, int j, int m) {
  return s[((static_cast<size_t>(c) * tr.window + t) * v + j) * tr.num_person + m];
}

TEST(InputTransformTest, DefaultCentreIsSpineMidOrSpine1) {
  EXPECT_EQ(DefaultTransform(core::SkeletonFromId("ntu25"), 64, 2).center_joint, 1);
  EXPECT_EQ(DefaultTransform(core::SkeletonFromId("smplh52"), 64, 2).center_joint, 3);
  EXPECT_EQ(DefaultTransform(core::SkeletonFromId("smpl24"), 64, 2).center_joint, 3);
}

TEST(InputTransformTest, EvalCropsTheCentreAndResizesLikeInterpolateAlignCornersFalse) {
  const int frames = 100, V = 4;
  InputTransform tr;
  tr.window = 16;
  tr.num_person = 2;
  tr.center_joint = 1;
  const std::vector<float> joints = Ramp(frames, 1, V);
  std::vector<float> out(3 * tr.window * V * tr.num_person);
  BuildSample({joints.data(), frames, 1, V}, tr, false, 0, out.data());
  // crop_eval 0.95: bias int(0.05 * 100 / 2) = 2, 96 frames from frame 2.
  // F.interpolate: src = (t + 0.5) * 96 / 16 - 0.5, a ramp stays a ramp.
  for (int t = 0; t < tr.window; ++t) {
    const double src = (t + 0.5) * 96.0 / 16 - 0.5;
    const double frame = 2 + src;  // x of actor 1 = frame index
    // Centred on joint 1 at frame 0: x - 0, y - 1, z - 0.
    EXPECT_NEAR(Sample(out, tr, V, 0, t, 2, 0), frame, 1e-4) << t;
    EXPECT_NEAR(Sample(out, tr, V, 1, t, 2, 0), 1.0, 1e-6);
    EXPECT_NEAR(Sample(out, tr, V, 2, t, 2, 0), 0.5 * frame, 1e-4);
    // A one-actor sequence leaves the second slot zero.
    for (int c = 0; c < 3; ++c) EXPECT_EQ(Sample(out, tr, V, c, t, 2, 1), 0.0f);
  }
}

TEST(InputTransformTest, A2mGruTakesConsecutiveFramesCentredOnTheRootOfTheFirst) {
  const core::Skeleton smpl = core::SkeletonFromId("smpl24");
  InputTransform tr = TransformForArch(A2mGruSpec(), smpl);
  EXPECT_TRUE(tr.consecutive);
  EXPECT_EQ(tr.window, 60);
  EXPECT_EQ(tr.num_person, 1);
  EXPECT_EQ(tr.center_joint, 0);
  EXPECT_FALSE(TransformForArch(CtrGcnLiteSpec(), smpl).consecutive);
  tr.rotation = 0;
  const int V = 24;
  const std::vector<float> joints = Ramp(100, 1, V);
  std::vector<float> out(3 * 60 * V);
  // Evaluation: the centred 60 frames, 20..79, unresized, minus the root of frame 0.
  BuildSample({joints.data(), 100, 1, V}, tr, false, 0, out.data());
  for (int t = 0; t < 60; ++t) {
    EXPECT_FLOAT_EQ(Sample(out, tr, V, 0, t, 5, 0), 20.0f + t) << t;
    EXPECT_FLOAT_EQ(Sample(out, tr, V, 1, t, 5, 0), 5.0f);
    EXPECT_FLOAT_EQ(Sample(out, tr, V, 2, t, 5, 0), 0.5f * (20 + t));
  }
  // Training: 60 consecutive frames from a start that depends on the key.
  std::set<float> starts;
  for (int k = 0; k < 20; ++k) {
    BuildSample({joints.data(), 100, 1, V}, tr, true, SampleKey(1, 0, k), out.data());
    const float first = Sample(out, tr, V, 0, 0, 0, 0);
    for (int t = 0; t < 60; ++t) ASSERT_FLOAT_EQ(Sample(out, tr, V, 0, t, 0, 0), first + t);
    EXPECT_GE(first, 0.0f);
    EXPECT_LE(first, 40.0f);
    starts.insert(first);
  }
  EXPECT_GT(starts.size(), 5u);
  // A clip shorter than the window is resized to it (the ends stay the ends).
  const std::vector<float> short_clip = Ramp(30, 1, V);
  BuildSample({short_clip.data(), 30, 1, V}, tr, false, 0, out.data());
  EXPECT_FLOAT_EQ(Sample(out, tr, V, 0, 0, 0, 0), 0.0f);
  EXPECT_FLOAT_EQ(Sample(out, tr, V, 0, 59, 0, 0), 29.0f);
}

TEST(InputTransformTest, TrainingAugmentationDependsOnTheKeyOnlyAndKeepsDistances) {
  const int frames = 80, V = 3;
  InputTransform tr;
  tr.window = 32;
  tr.num_person = 2;
  tr.center_joint = 0;
  const std::vector<float> joints = Ramp(frames, 2, V);
  const JointsView view{joints.data(), frames, 2, V};
  const size_t n = 3 * tr.window * V * tr.num_person;
  std::vector<float> a(n), b(n), c(n);
  BuildSample(view, tr, true, SampleKey(7, 3, 11), a.data());
  BuildSample(view, tr, true, SampleKey(7, 3, 11), b.data());
  BuildSample(view, tr, true, SampleKey(7, 4, 11), c.data());
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  // A rotation keeps the distance between joints 0 and 2 of actor 1 (2 in y)
  // in every frame.
  for (int t = 0; t < tr.window; ++t) {
    double d2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double d = Sample(a, tr, V, k, t, 2, 0) - Sample(a, tr, V, k, t, 0, 0);
      d2 += d * d;
    }
    EXPECT_NEAR(std::sqrt(d2), 2.0, 1e-4);
  }
}

TEST(InputTransformTest, ShortSequencesAreStretchedNotCroppedBelowTheWindow) {
  const int frames = 10, V = 2;
  InputTransform tr;
  tr.window = 32;
  tr.center_joint = 0;
  tr.rotation = 0;
  const std::vector<float> joints = Ramp(frames, 1, V);
  std::vector<float> out(3 * tr.window * V * tr.num_person);
  BuildSample({joints.data(), frames, 1, V}, tr, true, SampleKey(0, 0, 0), out.data());
  // The cropped length is min(max(floor(10 p), 32), 10) = 10: every frame is
  // kept, so x of joint 0 (the frame index) runs from frame 0 to frame 9.
  EXPECT_FLOAT_EQ(Sample(out, tr, V, 0, 0, 0, 0), 0.0f);
  EXPECT_FLOAT_EQ(Sample(out, tr, V, 0, tr.window - 1, 0, 0), 9.0f);
  for (int t = 1; t < tr.window; ++t)
    EXPECT_GE(Sample(out, tr, V, 0, t, 0, 0), Sample(out, tr, V, 0, t - 1, 0, 0));
}

// Random joints of two actors on `skeleton`, every frame, and the same
// motion turned by `yaw` about y and shifted.
std::vector<float> RandomMotion(int frames, int actors, int joints, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.0f, 0.3f);
  std::vector<float> v(static_cast<size_t>(frames) * actors * joints * 3);
  for (float& x : v) x = n(rng);
  return v;
}

std::vector<float> Turned(const std::vector<float>& v, double yaw) {
  std::vector<float> w(v.size());
  const double c = std::cos(yaw), s = std::sin(yaw);
  for (size_t i = 0; i < v.size(); i += 3) {
    w[i] = static_cast<float>(c * v[i] + s * v[i + 2] + 1.5);
    w[i + 1] = static_cast<float>(v[i + 1] - 0.2);
    w[i + 2] = static_cast<float>(-s * v[i] + c * v[i + 2] + 4.0);
  }
  return w;
}

TEST(InputTransformTest, FaceFrontMakesTheSampleIndependentOfTheViewAboutTheUpAxis) {
  const core::Skeleton sk = core::SkeletonFromId("smpl24");
  const int frames = 40, V = sk.num_joints();
  InputTransform tr = DefaultTransform(sk, 16, 2);
  ASSERT_EQ(tr.facing_joints[0], sk.Find("left_hip"));
  ASSERT_EQ(tr.facing_joints[3], sk.Find("right_shoulder"));
  EXPECT_FALSE(tr.face_front);  // CTR-GCN's own input: off
  tr.face_front = true;
  EXPECT_EQ(tr.Check(), "");
  const std::vector<float> a = RandomMotion(frames, 2, V, 3);
  const size_t n = 3 * tr.window * V * tr.num_person;
  std::vector<float> sa(n), sb(n), off(n), offb(n);
  BuildSample({a.data(), frames, 2, V}, tr, false, 0, sa.data());
  for (double yaw : {0.4, 1.9, -2.8}) {
    const std::vector<float> b = Turned(a, yaw);
    BuildSample({b.data(), frames, 2, V}, tr, false, 0, sb.data());
    for (size_t i = 0; i < n; ++i) ASSERT_NEAR(sa[i], sb[i], 1e-5) << yaw << " " << i;
    // Training samples too: the same key, the same augmentation after the turn.
    BuildSample({a.data(), frames, 2, V}, tr, true, SampleKey(1, 2, 3), off.data());
    BuildSample({b.data(), frames, 2, V}, tr, true, SampleKey(1, 2, 3), offb.data());
    for (size_t i = 0; i < n; ++i) ASSERT_NEAR(off[i], offb[i], 1e-5) << yaw << " " << i;
  }
  // Without it the turn shows.
  tr.face_front = false;
  const std::vector<float> b = Turned(a, 1.0);
  BuildSample({a.data(), frames, 2, V}, tr, false, 0, sa.data());
  BuildSample({b.data(), frames, 2, V}, tr, false, 0, sb.data());
  double diff = 0;
  for (size_t i = 0; i < n; ++i) diff = std::max(diff, std::abs(static_cast<double>(sa[i] - sb[i])));
  EXPECT_GT(diff, 0.1);
  // The turn puts actor 1's left-from-right direction at frame 0 on +x.
  tr.face_front = true;
  double R[9];
  FacingRotation({b.data(), frames, 2, V}, tr, R);
  const auto p = [&](int j, int c) { return static_cast<double>(b[static_cast<size_t>(j) * 3 + c]); };
  const double dx = p(tr.facing_joints[0], 0) - p(tr.facing_joints[1], 0) + p(tr.facing_joints[2], 0) -
                    p(tr.facing_joints[3], 0);
  const double dz = p(tr.facing_joints[0], 2) - p(tr.facing_joints[1], 2) + p(tr.facing_joints[2], 2) -
                    p(tr.facing_joints[3], 2);
  EXPECT_NEAR(R[6] * dx + R[8] * dz, 0.0, 1e-9);
  EXPECT_GT(R[0] * dx + R[2] * dz, 0.0);
  EXPECT_DOUBLE_EQ(R[4], 1.0);
  // A degenerate first frame (all zero) leaves the identity.
  std::vector<float> zero(a.size(), 0.0f);
  FacingRotation({zero.data(), frames, 2, V}, tr, R);
  EXPECT_DOUBLE_EQ(R[0], 1.0);
  EXPECT_DOUBLE_EQ(R[2], 0.0);
  // A skeleton without the joints cannot have it.
  tr.facing_joints[2] = -1;
  EXPECT_NE(tr.Check().find("left_shoulder"), std::string::npos);
}

TEST(InputTransformTest, HandsFromWristGiveJointsBelowAWristRelativeToIt) {
  const core::Skeleton sk = core::SkeletonFromId("smplh52");
  const int frames = 50, V = sk.num_joints();
  InputTransform tr = DefaultTransform(sk, 16, 2);
  const int lw = sk.Find("left_wrist"), rw = sk.Find("right_wrist");
  EXPECT_EQ(tr.wrist_of[sk.Find("right_index1")], rw);
  EXPECT_EQ(tr.wrist_of[sk.Find("right_thumb3")], rw);
  EXPECT_EQ(tr.wrist_of[sk.Find("left_pinky2")], lw);
  EXPECT_EQ(tr.wrist_of[lw], -1);
  EXPECT_EQ(tr.wrist_of[sk.Find("head")], -1);
  EXPECT_EQ(std::count_if(tr.wrist_of.begin(), tr.wrist_of.end(), [](int w) { return w >= 0; }), 30);
  const std::vector<float> a = RandomMotion(frames, 2, V, 9);
  const size_t n = 3 * tr.window * V * tr.num_person;
  for (bool face : {false, true}) {
    tr.face_front = face;
    std::vector<float> off(n), on(n);
    tr.hands_from_wrist = false;
    BuildSample({a.data(), frames, 2, V}, tr, true, SampleKey(3, 1, 4), off.data());
    tr.hands_from_wrist = true;
    BuildSample({a.data(), frames, 2, V}, tr, true, SampleKey(3, 1, 4), on.data());
    // The crop, resize and turn are linear: a finger's sample is its
    // centred sample minus its wrist's; every other joint is as before.
    for (int c = 0; c < 3; ++c)
      for (int t = 0; t < tr.window; ++t)
        for (int j = 0; j < V; ++j)
          for (int m = 0; m < 2; ++m) {
            const float expected = tr.wrist_of[j] >= 0
                                       ? Sample(off, tr, V, c, t, j, m) - Sample(off, tr, V, c, t, tr.wrist_of[j], m)
                                       : Sample(off, tr, V, c, t, j, m);
            ASSERT_NEAR(Sample(on, tr, V, c, t, j, m), expected, 1e-5) << face << " " << c << " " << t << " " << j;
          }
  }
  // ntu25's hand, tip and thumb hang from its wrists too.
  const core::Skeleton ntu = core::SkeletonFromId("ntu25");
  const InputTransform nt = DefaultTransform(ntu, 16, 2);
  EXPECT_EQ(nt.wrist_of[ntu.Find("right_hand_tip")], ntu.Find("right_wrist"));
  EXPECT_EQ(std::count_if(nt.wrist_of.begin(), nt.wrist_of.end(), [](int w) { return w >= 0; }), 6);
}

}  // namespace
}  // namespace dsag::classifier
