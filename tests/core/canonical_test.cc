#include "core/canonical.h"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include "core/rest_template.h"

namespace dsag::core {
namespace {

// The rest template standing (y up), then mapped by `axes` (a signed
// permutation) into another convention, `frames` frames, one actor.
Sequence Standing(const Skeleton& s, const Eigen::Matrix3d& axes, int frames = 10) {
  const auto offsets = RestOffsets(s);
  std::vector<Eigen::Vector3d> pos(s.num_joints());
  Sequence q;
  q.name = "standing";
  q.num_frames = frames;
  ActorMotion a;
  for (int t = 0; t < frames; ++t)
    for (int j = 0; j < s.num_joints(); ++j) {
      const Eigen::Vector3d o(offsets[3 * j], offsets[3 * j + 1], offsets[3 * j + 2]);
      pos[j] = (j == 0 ? Eigen::Vector3d(0.1 * t, 0.95, 0) : pos[s.parents[j]]) + o;
      const Eigen::Vector3d x = axes * pos[j];
      for (int k = 0; k < 3; ++k) a.joints.push_back(static_cast<float>(x[k]));
    }
  a.valid.assign(frames, 1);
  q.actors.push_back(a);
  return q;
}

TEST(DetectUpAxisTest, TellsYUpYDownAndZUp) {
  for (const Topology topology : {Topology::kSmplh52, Topology::kSmpl24, Topology::kSmplx55}) {
    const Skeleton s = MakeSkeleton(topology);
    Eigen::Matrix3d y_down = Eigen::Matrix3d::Identity();
    y_down(1, 1) = -1;  // action2motion / camera frames
    Eigen::Matrix3d z_up;
    z_up << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // AMASS: (x, -z, y)
    EXPECT_EQ(DetectUpAxis(s, Standing(s, Eigen::Matrix3d::Identity())).axis, "y");
    EXPECT_EQ(DetectUpAxis(s, Standing(s, y_down)).axis, "-y");
    EXPECT_EQ(DetectUpAxis(s, Standing(s, z_up)).axis, "z");
    EXPECT_EQ(DetectUpAxis(s, Standing(s, -z_up)).axis, "-z");
    EXPECT_GT(DetectUpAxis(s, Standing(s, y_down)).margin, 1.0);
    EXPECT_EQ(DetectUpAxis(s, Standing(s, y_down)).frames, 10);
  }
}

TEST(DetectUpAxisTest, SaysNothingWhenItCannotTell) {
  const Skeleton s = MakeSkeleton(Topology::kSmplh52);
  // Lying along x: the head is not above the feet along y or z.
  Eigen::Matrix3d lying;
  lying << 0, 1, 0, -1, 0, 0, 0, 0, 1;
  EXPECT_EQ(DetectUpAxis(s, Standing(s, lying)).axis, "");
  // No valid frame.
  Sequence q = Standing(s, Eigen::Matrix3d::Identity());
  q.actors[0].valid.assign(q.num_frames, 0);
  EXPECT_EQ(DetectUpAxis(s, q).axis, "");
  EXPECT_EQ(DetectUpAxis(s, q).frames, 0);
}

}  // namespace
}  // namespace dsag::core
