#include "core/rest_template.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/kinematics.h"

namespace dsag::core {
namespace {

struct P {
  double x, y, z;
};

P At(const std::vector<double>& v, int j) { return {v[3 * j], v[3 * j + 1], v[3 * j + 2]}; }

double Dist(const P& a, const P& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                   (a.z - b.z) * (a.z - b.z));
}

class RestTemplateTest : public ::testing::Test {
 protected:
  const Skeleton s_ = MakeSkeleton(Topology::kSmplh52);
  const std::vector<double> pos_ = RestJointPositions(s_, 1.70);
  P J(const std::string& name) const {
    const int j = s_.Find(name);
    EXPECT_GE(j, 0) << name;
    return At(pos_, j);
  }
  double Bone(const std::string& a, const std::string& b) const { return Dist(J(a), J(b)); }
};

TEST_F(RestTemplateTest, ScalesLinearlyWithHeight) {
  const std::vector<double> a = RestOffsets(s_, 1.50);
  const std::vector<double> b = RestOffsets(s_, 1.80);
  ASSERT_EQ(a.size(), 52u * 3);
  for (size_t k = 0; k < a.size(); ++k) EXPECT_NEAR(b[k], a[k] * 1.80 / 1.50, 1e-15) << k;
  const std::vector<double> d = RestOffsets(s_);
  const std::vector<double> e = RestOffsets(s_, kDefaultHeightM);
  EXPECT_EQ(d, e);
  EXPECT_THROW(RestOffsets(s_, 0.0), UsageError);
  EXPECT_THROW(RestOffsets(s_, std::nan("")), UsageError);
  EXPECT_THROW(RestOffsets(s_, 5.0), UsageError);
}

TEST_F(RestTemplateTest, BodyBoneLengthsArePlausibleAt170Cm) {
  // Adult ranges in metres for a 1.70 m subject (joint centre to centre).
  EXPECT_GT(Bone("left_hip", "left_knee"), 0.36);
  EXPECT_LT(Bone("left_hip", "left_knee"), 0.46);
  EXPECT_GT(Bone("left_knee", "left_ankle"), 0.36);
  EXPECT_LT(Bone("left_knee", "left_ankle"), 0.46);
  EXPECT_GT(Bone("left_shoulder", "left_elbow"), 0.26);
  EXPECT_LT(Bone("left_shoulder", "left_elbow"), 0.34);
  EXPECT_GT(Bone("left_elbow", "left_wrist"), 0.21);
  EXPECT_LT(Bone("left_elbow", "left_wrist"), 0.28);
  EXPECT_GT(Bone("left_hip", "right_hip"), 0.15);
  EXPECT_LT(Bone("left_hip", "right_hip"), 0.25);
  EXPECT_GT(Bone("left_shoulder", "right_shoulder"), 0.28);
  EXPECT_LT(Bone("left_shoulder", "right_shoulder"), 0.42);
  EXPECT_GT(Bone("left_ankle", "left_foot"), 0.10);
  EXPECT_LT(Bone("left_ankle", "left_foot"), 0.18);
  EXPECT_GT(Bone("pelvis", "neck"), 0.40);
  EXPECT_LT(Bone("pelvis", "neck"), 0.52);
  // Standing height: the head joint sits roughly 5-12 cm below the crown.
  const double floor_y = J("left_foot").y - 0.01 * 1.70;
  EXPECT_GT(J("head").y - floor_y, 1.70 - 0.16);
  EXPECT_LT(J("head").y - floor_y, 1.70 - 0.10);
  // Arm span at the last finger joints, a little under fingertip span (about
  // height, 0.95-1.10 H across adults).
  const double span = Bone("left_middle3", "right_middle3");
  EXPECT_GT(span, 0.95 * 1.70);
  EXPECT_LT(span, 1.10 * 1.70);
}

TEST_F(RestTemplateTest, FingerLengthsArePlausible) {
  for (const std::string side : {"left_", "right_"}) {
    for (const std::string f : {"index", "middle", "ring", "pinky", "thumb"}) {
      const double b12 = Bone(side + f + "1", side + f + "2");
      const double b23 = Bone(side + f + "2", side + f + "3");
      EXPECT_GT(b12, 0.025) << side << f;
      EXPECT_LT(b12, 0.055) << side << f;
      EXPECT_GT(b23, 0.015) << side << f;
      EXPECT_LT(b23, 0.035) << side << f;
      EXPECT_LT(b23, b12) << side << f;
      const double palm = Bone(side + "wrist", side + f + "1");
      EXPECT_GT(palm, 0.02) << side << f;
      EXPECT_LT(palm, 0.10) << side << f;
    }
    // Middle finger longest, pinky shortest.
    const double middle = Bone(side + "middle1", side + "middle2");
    const double pinky = Bone(side + "pinky1", side + "pinky2");
    EXPECT_GT(middle, Bone(side + "index1", side + "index2"));
    EXPECT_GT(middle, Bone(side + "ring1", side + "ring2"));
    EXPECT_LT(pinky, Bone(side + "ring1", side + "ring2"));
  }
}

TEST_F(RestTemplateTest, LeftAndRightAreMirrorImages) {
  int pairs = 0;
  for (int j = 0; j < s_.num_joints(); ++j) {
    const std::string& n = s_.names[j];
    if (n.rfind("left_", 0) != 0) continue;
    const P l = At(pos_, j);
    const P r = J("right_" + n.substr(5));
    EXPECT_EQ(l.x, -r.x) << n;
    EXPECT_EQ(l.y, r.y) << n;
    EXPECT_EQ(l.z, r.z) << n;
    EXPECT_GT(l.x, 0) << n;  // +x is the subject's left.
    ++pairs;
  }
  EXPECT_EQ(pairs, 8 + 15);  // hip knee ankle foot collar shoulder elbow wrist, 15 fingers.
  for (const char* mid : {"pelvis", "spine1", "spine2", "spine3", "neck", "head"})
    EXPECT_EQ(J(mid).x, 0.0) << mid;
}

TEST_F(RestTemplateTest, FrameIsYUpZForwardTPose) {
  EXPECT_EQ(J("pelvis").y, 0.0);
  EXPECT_GT(J("neck").y, J("spine3").y);
  EXPECT_GT(J("head").y, J("neck").y);
  EXPECT_LT(J("left_ankle").y, J("left_knee").y);
  EXPECT_GT(J("left_foot").z, J("left_ankle").z);  // Toes forward.
  // Arms straight out along x at shoulder height.
  EXPECT_EQ(J("left_wrist").y, J("left_shoulder").y);
  EXPECT_GT(J("left_wrist").x, J("left_elbow").x);
  EXPECT_EQ(J("left_wrist").z, 0.0);
  // Thumbs forward, index finger in front of the pinky.
  EXPECT_GT(J("left_thumb3").z, 0.0);
  EXPECT_GT(J("left_index1").z, J("left_pinky1").z);
}

TEST_F(RestTemplateTest, IdentityPoseForwardKinematicsReproducesTemplate) {
  for (const Skeleton& s :
       {MakeSkeleton(Topology::kSmplh52), MakeSkeleton(Topology::kSmplh52, Compat::kDsagRelease),
        MakeSkeleton(Topology::kSmplx55), MakeSkeleton(Topology::kSmpl24)}) {
    const int J = s.num_joints();
    const std::vector<double> offsets = RestOffsets(s);
    const std::vector<double> pos = RestJointPositions(s);
    EXPECT_EQ(offsets[0], 0.0);
    std::vector<double> local(J * 9, 0.0);
    for (int j = 0; j < J; ++j) local[9 * j] = local[9 * j + 4] = local[9 * j + 8] = 1.0;
    const double root[3] = {0, 0, 0};
    std::vector<double> x(J * 3);
    ForwardKinematics<double>(s.parents.data(), J, local.data(), offsets.data(), root, nullptr,
                              x.data());
    for (int k = 0; k < 3 * J; ++k) EXPECT_NEAR(x[k], pos[k], 1e-15) << s.Id() << " " << k;
  }
  // The compat variant's offsets follow its parents: joint 23 (left_index2)
  // hangs from the wrist there.
  const std::vector<double> std_off = RestOffsets(MakeSkeleton(Topology::kSmplh52));
  const std::vector<double> rel_off =
      RestOffsets(MakeSkeleton(Topology::kSmplh52, Compat::kDsagRelease));
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(rel_off[3 * 23 + k], std_off[3 * 22 + k] + std_off[3 * 23 + k], 1e-15);
}

TEST_F(RestTemplateTest, DerivedTopologiesShareJointPositions) {
  const Skeleton x = MakeSkeleton(Topology::kSmplx55);
  const std::vector<double> px = RestJointPositions(x);
  for (int j = 0; j < s_.num_joints(); ++j) {
    const P a = At(pos_, j), b = At(px, x.Find(s_.names[j]));
    EXPECT_EQ(a.x, b.x);
    EXPECT_EQ(a.y, b.y);
    EXPECT_EQ(a.z, b.z);
  }
  // Eyes in front of and above the head joint, 5-8 cm apart.
  const P le = At(px, x.Find("left_eye")), re = At(px, x.Find("right_eye"));
  const P head = At(px, x.Find("head"));
  EXPECT_GT(le.z, head.z);
  EXPECT_GT(le.y, head.y);
  EXPECT_GT(Dist(le, re), 0.05);
  EXPECT_LT(Dist(le, re), 0.08);
  EXPECT_LT(At(px, x.Find("jaw")).y, head.y);
  const Skeleton s24 = MakeSkeleton(Topology::kSmpl24);
  const std::vector<double> p24 = RestJointPositions(s24);
  const P hand = At(p24, s24.Find("left_hand"));
  EXPECT_EQ(hand.x, J("left_middle1").x);
  EXPECT_GT(Dist(hand, At(p24, s24.Find("left_wrist"))), 0.06);
}

TEST_F(RestTemplateTest, Ntu25HasNoTemplate) {
  EXPECT_THROW(RestOffsets(MakeSkeleton(Topology::kNtu25)), UsageError);
  Skeleton renamed = s_;
  renamed.names[5] = "some_joint";
  EXPECT_THROW(RestOffsets(renamed), UsageError);
}

}  // namespace
}  // namespace dsag::core
