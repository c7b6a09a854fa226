#include "core/skeleton.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "core/error.h"

namespace dsag::core {
namespace {

// Parent tables as printed in PROTOCOL.md §1.
const std::vector<int> kSmplx55Parents = {-1, 0,  0,  0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  9,
                                          9,  12, 13, 14, 16, 17, 18, 19, 15, 15, 15, 20, 25, 26,
                                          20, 28, 29, 20, 31, 32, 20, 34, 35, 20, 37, 38, 21, 40,
                                          41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53};
const std::vector<int> kSmplh52Parents = {-1, 0,  0,  0,  1,  2,  3,  4,  5,  6,  7,  8,  9,
                                          9,  9,  12, 13, 14, 16, 17, 18, 19, 20, 22, 23, 20,
                                          25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 21, 37,
                                          38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50};
const std::vector<int> kSmpl24Parents = {-1, 0, 0, 0,  1,  2,  3,  4,  5,  6,  7,  8,
                                         9,  9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21};
// Kinect v2 bones rooted at SpineBase, hand tip and thumb on the hand joint.
const std::vector<int> kNtu25Parents = {-1, 0,  20, 2, 20, 4,  5,  6, 20, 8, 9,  10, 0,
                                        12, 13, 14, 0, 16, 17, 18, 1, 7,  7, 11, 11};

TEST(SkeletonTest, ParentsMatchProtocolForEveryTopology) {
  EXPECT_EQ(MakeSkeleton(Topology::kSmplx55).parents, kSmplx55Parents);
  EXPECT_EQ(MakeSkeleton(Topology::kSmplh52).parents, kSmplh52Parents);
  EXPECT_EQ(MakeSkeleton(Topology::kSmpl24).parents, kSmpl24Parents);
  EXPECT_EQ(MakeSkeleton(Topology::kNtu25).parents, kNtu25Parents);
}

TEST(SkeletonTest, JointNamesFollowSmplxOrder) {
  const Skeleton x = MakeSkeleton(Topology::kSmplx55);
  ASSERT_EQ(x.num_joints(), 55);
  EXPECT_EQ(x.names[0], "pelvis");
  EXPECT_EQ(x.names[15], "head");
  EXPECT_EQ(x.names[21], "right_wrist");
  EXPECT_EQ(x.names[22], "jaw");
  EXPECT_EQ(x.names[24], "right_eye");
  // Each hand: index, middle, pinky, ring, thumb, three joints each.
  EXPECT_EQ(x.names[25], "left_index1");
  EXPECT_EQ(x.names[28], "left_middle1");
  EXPECT_EQ(x.names[31], "left_pinky1");
  EXPECT_EQ(x.names[34], "left_ring1");
  EXPECT_EQ(x.names[39], "left_thumb3");
  EXPECT_EQ(x.names[40], "right_index1");
  EXPECT_EQ(x.names[54], "right_thumb3");
  const Skeleton ntu = MakeSkeleton(Topology::kNtu25);
  EXPECT_EQ(ntu.names[20], "spine_shoulder");
  EXPECT_EQ(ntu.names[24], "right_thumb");
}

TEST(SkeletonTest, Smplh52IsSmplx55WithoutJawAndEyes) {
  const Skeleton h = MakeSkeleton(Topology::kSmplh52);
  const Skeleton x = MakeSkeleton(Topology::kSmplx55);
  const std::vector<int>& map = Smplh52FromSmplx55();
  ASSERT_EQ(map.size(), 52u);
  EXPECT_EQ(map[21], 21);
  EXPECT_EQ(map[22], 25);
  EXPECT_EQ(map[51], 54);
  for (int j = 0; j < 52; ++j) {
    EXPECT_EQ(h.names[j], x.names[map[j]]) << j;
    // Parents map through the same table (the root excepted).
    if (j > 0) {
      EXPECT_EQ(map[h.parents[j]], x.parents[map[j]]) << j;
    }
  }
}

TEST(SkeletonTest, DsagReleaseCompatHasItsTwoWrongFingerParents) {
  const Skeleton s = MakeSkeleton(Topology::kSmplh52, Compat::kDsagRelease);
  std::vector<int> expected = kSmplh52Parents;
  expected[23] = 20;
  expected[38] = 21;
  EXPECT_EQ(s.parents, expected);
  // The release's own table (skelemoa/dsag pose.py, parent_array).
  const std::vector<int> release = {-1, 0,  0,  0,  1,  2,  3,  4,  5,  6,  7,  8,  9,
                                    9,  9,  12, 13, 14, 16, 17, 18, 19, 20, 20, 23, 20,
                                    25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 21, 21,
                                    38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50};
  EXPECT_EQ(s.parents, release);
  EXPECT_EQ(s.Id(), "smplh52+dsag-release");
  EXPECT_EQ(CheckSkeleton(s), "");
}

TEST(SkeletonTest, IndexSetsAndWrists) {
  const Skeleton h = MakeSkeleton(Topology::kSmplh52);
  ASSERT_EQ(h.body_joints.size(), 22u);
  ASSERT_EQ(h.hand_joints.size(), 30u);
  EXPECT_EQ(h.body_joints.front(), 0);
  EXPECT_EQ(h.body_joints.back(), 21);
  EXPECT_EQ(h.hand_joints.front(), 22);
  EXPECT_EQ(h.hand_joints.back(), 51);
  EXPECT_EQ(h.left_wrist, h.Find("left_wrist"));
  EXPECT_EQ(h.right_wrist, h.Find("right_wrist"));
  // Every finger joint hangs, directly or not, from its own wrist.
  for (int j : h.hand_joints) {
    int k = j;
    while (k != h.left_wrist && k != h.right_wrist && k > 0) k = h.parents[k];
    const bool left = h.names[j].rfind("left_", 0) == 0;
    EXPECT_EQ(k, left ? h.left_wrist : h.right_wrist) << h.names[j];
  }
  const Skeleton x = MakeSkeleton(Topology::kSmplx55);
  EXPECT_EQ(x.hand_joints.front(), 25);
  EXPECT_EQ(x.hand_joints.back(), 54);
  const Skeleton s = MakeSkeleton(Topology::kSmpl24);
  EXPECT_EQ(s.hand_joints, (std::vector<int>{22, 23}));
  const Skeleton ntu = MakeSkeleton(Topology::kNtu25);
  EXPECT_EQ(ntu.left_wrist, ntu.Find("left_wrist"));
  EXPECT_EQ(ntu.right_wrist, 10);
  EXPECT_EQ(ntu.body_joints.size() + ntu.hand_joints.size(), 25u);
}

TEST(SkeletonTest, IdsRoundTrip) {
  for (const char* id : {"smplh52", "smplh52+dsag-release", "smplx55", "smpl24", "ntu25"}) {
    const Skeleton s = SkeletonFromId(id);
    EXPECT_EQ(s.Id(), id);
    EXPECT_EQ(CheckSkeleton(s), "") << id;
  }
  EXPECT_THROW(SkeletonFromId("smplh53"), UsageError);
  EXPECT_THROW(SkeletonFromId(""), UsageError);
}

TEST(SkeletonTest, TopologicalOrderHoldsForSmplFamilyOnly) {
  EXPECT_TRUE(IsTopologicallyOrdered(MakeSkeleton(Topology::kSmplh52)));
  EXPECT_TRUE(IsTopologicallyOrdered(MakeSkeleton(Topology::kSmplh52, Compat::kDsagRelease)));
  EXPECT_TRUE(IsTopologicallyOrdered(MakeSkeleton(Topology::kSmplx55)));
  EXPECT_TRUE(IsTopologicallyOrdered(MakeSkeleton(Topology::kSmpl24)));
  // Kinect's neck (2) hangs from spine_shoulder (20).
  EXPECT_FALSE(IsTopologicallyOrdered(MakeSkeleton(Topology::kNtu25)));
}

TEST(SkeletonTest, CheckSkeletonFindsBrokenTrees) {
  Skeleton s = MakeSkeleton(Topology::kSmpl24);
  Skeleton bad = s;
  bad.parents[0] = 3;
  EXPECT_NE(CheckSkeleton(bad), "");
  bad = s;
  bad.parents[5] = 24;
  EXPECT_NE(CheckSkeleton(bad).find("out of range"), std::string::npos);
  bad = s;
  bad.parents[5] = 5;
  EXPECT_NE(CheckSkeleton(bad), "");
  bad = s;
  bad.parents[4] = 7;  // 4 -> 7 -> 4: a cycle not reaching the root.
  EXPECT_NE(CheckSkeleton(bad).find("cycle"), std::string::npos);
  bad = s;
  bad.parents[4] = 9;   // The walk from 4 reaches 9 ...
  bad.parents[9] = -1;  // ... whose parent is out of range: found before any walk.
  EXPECT_NE(CheckSkeleton(bad).find("parent of joint 9 is out of range"), std::string::npos);
  bad = s;
  bad.names[3] = "pelvis";
  EXPECT_NE(CheckSkeleton(bad).find("unique"), std::string::npos);
  bad = s;
  bad.names.pop_back();
  EXPECT_NE(CheckSkeleton(bad), "");
  bad.names.clear();
  bad.parents.clear();
  EXPECT_NE(CheckSkeleton(bad), "");
}

TEST(SkeletonTest, FindReturnsIndexOrMinusOne) {
  const Skeleton s = MakeSkeleton(Topology::kSmplh52);
  EXPECT_EQ(s.Find("pelvis"), 0);
  EXPECT_EQ(s.Find("left_index1"), 22);
  EXPECT_EQ(s.Find("right_thumb3"), 51);
  EXPECT_EQ(s.Find("jaw"), -1);
}

}  // namespace
}  // namespace dsag::core
