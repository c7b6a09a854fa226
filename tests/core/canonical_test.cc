#include "core/canonical.h"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include "core/error.h"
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


JointsView ViewOf(const Sequence& q, int joints) {
  return {q.actors[0].joints.data(), q.num_frames, 1, joints};
}

TEST(DetectUpAxisTest, JointsAloneTellTheSameAsASequence) {
  const Skeleton s = MakeSkeleton(Topology::kSmpl24);
  Eigen::Matrix3d z_up;
  z_up << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  const Sequence q = Standing(s, z_up);
  EXPECT_EQ(DetectUpAxis(s, ViewOf(q, s.num_joints())).axis, "z");
  EXPECT_DOUBLE_EQ(DetectUpAxis(s, ViewOf(q, s.num_joints())).margin, DetectUpAxis(s, q).margin);
  EXPECT_EQ(DetectUpAxis(s, JointsView{q.actors[0].joints.data(), q.num_frames, 1, 23}).axis, "");  // wrong J
}

TEST(CanonicalTest, UnitsFromThePoseSpread) {
  const Skeleton s = MakeSkeleton(Topology::kSmpl24);
  const Sequence q = Standing(s, Eigen::Matrix3d::Identity());
  const double spread = PoseSpread(ViewOf(q, s.num_joints()));
  EXPECT_GT(spread, 0.4);
  EXPECT_LT(spread, 1.2);
  EXPECT_EQ(MetresPerUnitForSpread(spread), 1.0);
  EXPECT_EQ(MetresPerUnitForSpread(spread * 100), 0.01);
  EXPECT_EQ(MetresPerUnitForSpread(spread * 1000), 0.001);
  EXPECT_EQ(MetresPerUnitForSpread(spread * 1e6), 0.0);
  EXPECT_EQ(MetresPerUnitForSpread(0.0), 0.0);
}

TEST(CanonicalTest, DecidesMillimetresZUpAndBringsThemBack) {
  const Skeleton s = MakeSkeleton(Topology::kSmpl24);
  Eigen::Matrix3d z_up;
  z_up << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  const Sequence y = Standing(s, Eigen::Matrix3d::Identity());
  Sequence z = Standing(s, z_up);
  for (float& v : z.actors[0].joints) v *= 1000.0f;
  const auto sample = [&](int64_t, std::vector<float>*) { return ViewOf(z, s.num_joints()); };
  const Canonical c = DecideCanonical(s, 5, sample, "auto", "auto", "z.npz");
  EXPECT_EQ(c.units, "mm");
  EXPECT_EQ(c.up, "z");
  EXPECT_EQ(c.units_how, "detected");
  EXPECT_EQ(c.up_how, "detected");
  EXPECT_FALSE(c.IsIdentity());
  std::vector<float> back = z.actors[0].joints;
  c.Apply(back.data(), back.size() / 3);
  for (size_t k = 0; k < back.size(); ++k) EXPECT_NEAR(back[k], y.actors[0].joints[k], 1e-5) << k;
  // Given values win over what the data says; bad values are usage errors.
  const Canonical given = DecideCanonical(s, 5, sample, "y", "m", "z.npz");
  EXPECT_TRUE(given.IsIdentity());
  EXPECT_EQ(given.up_how, "given");
  EXPECT_THROW(DecideCanonical(s, 5, sample, "x", "auto", "z.npz"), UsageError);
  EXPECT_THROW(DecideCanonical(s, 5, sample, "auto", "inch", "z.npz"), UsageError);
  // Units that are none of m, cm, mm are an input error naming the file.
  Sequence huge = z;
  for (float& v : huge.actors[0].joints) v *= 1000.0f;
  try {
    DecideCanonical(s, 5, [&](int64_t, std::vector<float>*) { return ViewOf(huge, s.num_joints()); }, "auto",
                    "auto", "huge.npz");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("huge.npz"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--units"), std::string::npos) << e.what();
  }
  // An up axis nothing tells: y, assumed.
  Eigen::Matrix3d lying;
  lying << 0, 1, 0, -1, 0, 0, 0, 0, 1;
  const Sequence l = Standing(s, lying);
  const Canonical a =
      DecideCanonical(s, 1, [&](int64_t, std::vector<float>*) { return ViewOf(l, s.num_joints()); }, "auto",
                      "auto", "lying.npz");
  EXPECT_EQ(a.up, "y");
  EXPECT_EQ(a.up_how, "assumed");
}

}  // namespace
}  // namespace dsag::core
