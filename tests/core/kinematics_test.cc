#include "core/kinematics.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "core/error.h"
#include "core/rest_template.h"
#include "core/rotation.h"

namespace dsag::core {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::vector<double> RowMajor(const Eigen::Matrix3d& R) {
  std::vector<double> out(9);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out[3 * i + j] = R(i, j);
  return out;
}

// T frames of J random local rotations (angles up to 1.5 rad), as matrices.
std::vector<double> RandomLocalRotations(int64_t T, int J, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0, 0.6);
  std::vector<double> out;
  for (int64_t i = 0; i < T * J; ++i) {
    const Eigen::Vector3d aa(normal(rng), normal(rng), normal(rng));
    const std::vector<double> R = RowMajor(AngleAxisToRotationMatrix(aa));
    out.insert(out.end(), R.begin(), R.end());
  }
  return out;
}

TEST(KinematicsTest, HandWorkedThreeJointChain) {
  const int parents[3] = {-1, 0, 1};
  // L0 = 90 deg about z, L1 = 90 deg about x, L2 = identity.
  std::vector<double> local;
  for (const Eigen::Vector3d& aa :
       {Eigen::Vector3d(0, 0, kPi / 2), Eigen::Vector3d(kPi / 2, 0, 0), Eigen::Vector3d(0, 0, 0)}) {
    const std::vector<double> R = RowMajor(AngleAxisToRotationMatrix(aa));
    local.insert(local.end(), R.begin(), R.end());
  }
  const double offsets[9] = {0, 0, 0, 1, 0, 0, 0, 2, 0};
  const double root[3] = {1, 2, 3};
  double global[27], pos[9];
  ForwardKinematics(parents, 3, local.data(), offsets, root, global, pos);
  // x0 = root; x1 = x0 + Rz (1,0,0) = (1,3,3); x2 = x1 + Rz Rx (0,2,0)
  // = x1 + Rz (0,0,2) = (1,3,5).
  const double expected[9] = {1, 2, 3, 1, 3, 3, 1, 3, 5};
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(pos[k], expected[k], 1e-15) << k;
  // G2 = Rz Rx: maps x -> y, y -> z, z -> x.
  const double G2[9] = {0, 0, 1, 1, 0, 0, 0, 1, 0};
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(global[18 + k], G2[k], 1e-15) << k;
  // Without a global-rotation buffer the positions are the same.
  double pos2[9];
  ForwardKinematics<double>(parents, 3, local.data(), offsets, root, nullptr, pos2);
  for (int k = 0; k < 9; ++k) EXPECT_EQ(pos2[k], pos[k]);
  // offset_0 is added to the root unrotated.
  const double offsets_shifted[9] = {0.5, 0, 0, 1, 0, 0, 0, 2, 0};
  ForwardKinematics<double>(parents, 3, local.data(), offsets_shifted, root, nullptr, pos2);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(pos2[3 * j], pos[3 * j] + 0.5, 1e-15);
}

TEST(KinematicsTest, BatchedSixdMatchesPerFrameTemplate) {
  const Skeleton s = MakeSkeleton(Topology::kSmplh52);
  const int J = s.num_joints();
  const int64_t T = 37;
  const std::vector<double> local = RandomLocalRotations(T, J, 11);
  std::vector<double> sixd(T * J * 6);
  RotationMatricesToSixd(local.data(), T * J, sixd.data());
  const std::vector<double> offsets = RestOffsets(s);
  std::vector<double> root(T * 3);
  for (int64_t t = 0; t < T; ++t) root[3 * t] = 0.01 * t;

  std::vector<double> joints(T * J * 3), global(T * J * 9);
  EXPECT_EQ(ForwardKinematicsSixd(s.parents, T, sixd.data(), offsets.data(), root.data(),
                                  joints.data(), global.data()),
            0);
  std::vector<double> joints_m(T * J * 3);
  ForwardKinematicsMatrices(s.parents, T, local.data(), offsets.data(), root.data(),
                            joints_m.data());
  std::vector<float> sixd_f(sixd.begin(), sixd.end()), off_f(offsets.begin(), offsets.end()),
      root_f(root.begin(), root.end()), joints_f(T * J * 3);
  ForwardKinematicsSixd(s.parents, T, sixd_f.data(), off_f.data(), root_f.data(), joints_f.data());

  std::vector<double> g(J * 9), p(J * 3);
  for (int64_t t = 0; t < T; ++t) {
    ForwardKinematics(s.parents.data(), J, local.data() + t * J * 9, offsets.data(),
                      root.data() + 3 * t, g.data(), p.data());
    for (int k = 0; k < 3 * J; ++k) {
      EXPECT_NEAR(joints[t * J * 3 + k], p[k], 1e-13);
      EXPECT_NEAR(joints_m[t * J * 3 + k], p[k], 1e-13);
      EXPECT_NEAR(joints_f[t * J * 3 + k], p[k], 2e-6);
    }
    for (int k = 0; k < 9 * J; ++k) EXPECT_NEAR(global[t * J * 9 + k], g[k], 1e-13);
    // Rigid motion keeps every bone length.
    for (int j = 1; j < J; ++j) {
      const double* a = &joints[(t * J + j) * 3];
      const double* b = &joints[(t * J + s.parents[j]) * 3];
      const double len = std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                                   (a[2] - b[2]) * (a[2] - b[2]));
      const double* o = &offsets[3 * j];
      EXPECT_NEAR(len, std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]), 1e-13);
    }
  }
}

TEST(KinematicsTest, BatchedResultDoesNotDependOnThreadCount) {
  const Skeleton s = MakeSkeleton(Topology::kSmplx55);
  const int J = s.num_joints();
  const int64_t T = 300;
  const std::vector<double> local = RandomLocalRotations(T, J, 12);
  std::vector<float> sixd(T * J * 6);
  {
    std::vector<double> d(T * J * 6);
    RotationMatricesToSixd(local.data(), T * J, d.data());
    for (size_t i = 0; i < d.size(); ++i) sixd[i] = static_cast<float>(d[i]);
  }
  sixd[6 * 5] = sixd[6 * 5 + 2] = sixd[6 * 5 + 4] = 0;  // One degenerate rotation.
  const std::vector<double> off = RestOffsets(s);
  const std::vector<float> offsets(off.begin(), off.end());
  const std::vector<float> root(T * 3, 0.25f);
  std::vector<float> one(T * J * 3), many(T * J * 3);
  int64_t bad_one, bad_many;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    bad_one =
        ForwardKinematicsSixd(s.parents, T, sixd.data(), offsets.data(), root.data(), one.data());
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 4);
    bad_many =
        ForwardKinematicsSixd(s.parents, T, sixd.data(), offsets.data(), root.data(), many.data());
  }
  EXPECT_EQ(bad_one, 1);
  EXPECT_EQ(bad_many, 1);
  EXPECT_EQ(std::memcmp(one.data(), many.data(), one.size() * sizeof(float)), 0);
}

TEST(KinematicsTest, RejectsParentsOutOfTopologicalOrder) {
  const Skeleton ntu = MakeSkeleton(Topology::kNtu25);
  std::vector<float> sixd(25 * 6, 0), offsets(25 * 3, 0), root(3, 0), joints(25 * 3);
  EXPECT_THROW(ForwardKinematicsSixd(ntu.parents, 1, sixd.data(), offsets.data(), root.data(),
                                     joints.data()),
               InputError);
  EXPECT_THROW(CheckForwardKinematicsSkeleton({}), InputError);
  EXPECT_THROW(CheckForwardKinematicsSkeleton({0, 0}), InputError);
  EXPECT_NO_THROW(CheckForwardKinematicsSkeleton({-1, 0, 0, 1}));
}

// Poses a skeleton with random rotations and returns joints and global
// rotations of T frames.
void Pose(const Skeleton& s, int64_t T, const std::vector<double>& offsets, uint32_t seed,
          std::vector<double>* joints, std::vector<double>* global) {
  const int J = s.num_joints();
  const std::vector<double> local = RandomLocalRotations(T, J, seed);
  std::vector<double> root(T * 3);
  for (int64_t k = 0; k < T * 3; ++k) root[k] = 0.1 * std::sin(0.3 * k);
  joints->assign(T * J * 3, 0);
  global->assign(T * J * 9, 0);
  ForwardKinematicsMatrices(s.parents, T, local.data(), offsets.data(), root.data(), joints->data(),
                            global->data());
}

TEST(KinematicsTest, InverseRecoversRestOffsets) {
  const Skeleton s = MakeSkeleton(Topology::kSmplh52);
  const int J = s.num_joints();
  const int64_t T = 20;
  const std::vector<double> offsets = RestOffsets(s, 1.83);
  std::vector<double> joints, global;
  Pose(s, T, offsets, 13, &joints, &global);
  const std::vector<double> back =
      RestOffsetsFromPosedJoints(s, T, joints.data(), global.data(), nullptr);
  ASSERT_EQ(back.size(), offsets.size());
  for (int k = 3; k < 3 * J; ++k) EXPECT_NEAR(back[k], offsets[k], 1e-14) << k;
  EXPECT_EQ(back[0], 0.0);

  // Frames marked invalid are ignored, however wrong their values.
  std::vector<uint8_t> valid(T, 1);
  for (int64_t t : {3, 7}) {
    valid[t] = 0;
    for (int k = 0; k < 3 * J; ++k) joints[t * J * 3 + k] = 100.0 + k;
  }
  // A non-finite joint is skipped for the joints it touches only.
  joints[(11 * J + 30) * 3] = std::nan("");
  std::vector<float> joints_f(joints.begin(), joints.end()), global_f(global.begin(), global.end());
  const std::vector<double> masked =
      RestOffsetsFromPosedJoints(s, T, joints.data(), global.data(), valid.data());
  const std::vector<double> masked_f =
      RestOffsetsFromPosedJoints(s, T, joints_f.data(), global_f.data(), valid.data());
  for (int k = 3; k < 3 * J; ++k) {
    EXPECT_NEAR(masked[k], offsets[k], 1e-14) << k;
    EXPECT_NEAR(masked_f[k], offsets[k], 1e-6) << k;
  }

  // Noise on the joints averages out over frames.
  std::mt19937 rng(14);
  std::normal_distribution<double> noise(0, 0.002);
  const int64_t T2 = 400;
  std::vector<double> j2, g2;
  Pose(s, T2, offsets, 15, &j2, &g2);
  for (double& v : j2) v += noise(rng);
  const std::vector<double> noisy =
      RestOffsetsFromPosedJoints(s, T2, j2.data(), g2.data(), nullptr);
  // Each offset is the difference of two noisy joints: sigma sqrt(2 / T2).
  for (int k = 3; k < 3 * J; ++k)
    EXPECT_NEAR(noisy[k], offsets[k], 5 * 0.002 * std::sqrt(2.0 / T2));
}

TEST(KinematicsTest, InverseThrowsWhenAJointHasNoUsableFrame) {
  const Skeleton s = MakeSkeleton(Topology::kSmpl24);
  const std::vector<double> offsets = RestOffsets(s);
  std::vector<double> joints, global;
  Pose(s, 2, offsets, 16, &joints, &global);
  const int J = s.num_joints();
  joints[(0 * J + 23) * 3 + 1] = std::nan("");
  joints[(1 * J + 23) * 3 + 2] = std::numeric_limits<double>::infinity();
  try {
    RestOffsetsFromPosedJoints(s, 2, joints.data(), global.data(), nullptr);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "joint 'right_hand'");
    EXPECT_NE(std::string(e.what()).find("found 0"), std::string::npos) << e.what();
  }
  const std::vector<uint8_t> none(2, 0);
  EXPECT_THROW(RestOffsetsFromPosedJoints(s, 2, joints.data(), global.data(), none.data()),
               InputError);
  RestOffsetsOptions bad;
  bad.min_frames = 0;
  EXPECT_NE(bad.Check(), "");
  EXPECT_THROW(RestOffsetsFromPosedJoints(s, 2, joints.data(), global.data(), nullptr, bad),
               UsageError);
}

TEST(KinematicsTest, SymmetrizedOffsetsHaveEqualLeftRightLengths) {
  const Skeleton s = MakeSkeleton(Topology::kSmplh52);
  std::vector<double> offsets = RestOffsets(s);
  // Make the left forearm 10% longer and the right one 10% shorter.
  const int le = s.Find("left_wrist"), re = s.Find("right_wrist");
  for (int k = 0; k < 3; ++k) {
    offsets[3 * le + k] *= 1.1;
    offsets[3 * re + k] *= 0.9;
  }
  const double original =
      std::sqrt(offsets[3 * le] * offsets[3 * le] + offsets[3 * le + 1] * offsets[3 * le + 1] +
                offsets[3 * le + 2] * offsets[3 * le + 2]) /
      1.1;
  std::vector<double> joints, global;
  Pose(s, 5, offsets, 17, &joints, &global);
  RestOffsetsOptions o;
  o.symmetrize = true;
  const std::vector<double> sym =
      RestOffsetsFromPosedJoints(s, 5, joints.data(), global.data(), nullptr, o);
  auto length = [&](int j) {
    return std::sqrt(sym[3 * j] * sym[3 * j] + sym[3 * j + 1] * sym[3 * j + 1] +
                     sym[3 * j + 2] * sym[3 * j + 2]);
  };
  EXPECT_NEAR(length(le), original, 1e-12);
  EXPECT_NEAR(length(re), original, 1e-12);
  for (int j = 0; j < s.num_joints(); ++j) {
    const std::string& n = s.names[j];
    if (n.rfind("left_", 0) != 0) continue;
    EXPECT_NEAR(length(j), length(s.Find("right_" + n.substr(5))), 1e-12) << n;
  }
  // Directions are kept: the left forearm still points along +x.
  EXPECT_NEAR(sym[3 * le] / length(le), 1.0, 1e-12);
}

// FK through Gram-Schmidt 6D, differentiated by ceres::Jet, against central
// finite differences.
TEST(KinematicsTest, JetDerivativesMatchFiniteDifferences) {
  constexpr int J = 4;
  constexpr int N = 6 * J + 3;  // 6D per joint, then the root.
  using Jet = ceres::Jet<double, N>;
  const int parents[J] = {-1, 0, 1, 1};
  const double offsets[J * 3] = {0, 0, 0, 0.1, 0.2, 0, 0, 0.3, 0.05, -0.2, 0.1, 0.1};
  std::vector<double> x(N);
  {
    const std::vector<double> local = RandomLocalRotations(1, J, 18);
    RotationMatricesToSixd(local.data(), J, x.data());
    // Off the manifold on purpose: Gram-Schmidt must be differentiated too.
    for (int i = 0; i < 6 * J; ++i) x[i] *= 1.0 + 0.1 * std::sin(i);
    x[6 * J] = 0.3;
    x[6 * J + 1] = -0.1;
    x[6 * J + 2] = 2.0;
  }
  auto fk = [&](const auto* params, auto* pos) {
    using T = std::decay_t<decltype(params[0])>;
    T local[J * 9], off[J * 3], global[J * 9];
    for (int j = 0; j < J; ++j) SixdToRotationMatrix(params + 6 * j, local + 9 * j);
    for (int k = 0; k < J * 3; ++k) off[k] = T(offsets[k]);
    ForwardKinematics(parents, J, local, off, params + 6 * J, global, pos);
  };
  std::vector<Jet> xj(N);
  for (int i = 0; i < N; ++i) xj[i] = Jet(x[i], i);
  Jet pos_j[J * 3];
  fk(xj.data(), pos_j);
  const double h = 1e-6;
  for (int i = 0; i < N; ++i) {
    std::vector<double> xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    double pp[J * 3], pm[J * 3];
    fk(xp.data(), pp);
    fk(xm.data(), pm);
    for (int k = 0; k < J * 3; ++k) {
      const double fd = (pp[k] - pm[k]) / (2 * h);
      EXPECT_NEAR(pos_j[k].v[i], fd, 1e-8) << "output " << k << " parameter " << i;
    }
  }
  // The root moves every joint one to one.
  for (int j = 0; j < J; ++j) EXPECT_EQ(pos_j[3 * j + 1].v[6 * J + 1], 1.0);
}

// Rodrigues through Jets: finite derivatives at zero (the Taylor branch) and
// agreement with finite differences elsewhere.
TEST(KinematicsTest, JetRodriguesDerivativesAreFiniteAtZero) {
  using Jet = ceres::Jet<double, 3>;
  const Jet zero[3] = {Jet(0.0, 0), Jet(0.0, 1), Jet(0.0, 2)};
  Jet R[9];
  AngleAxisToRotationMatrix(zero, R);
  // dR/dw_k at 0 is the cross-product matrix [e_k]x.
  EXPECT_EQ(R[7].v[0], 1.0);   // d R(2,1) / d w_x
  EXPECT_EQ(R[5].v[0], -1.0);  // d R(1,2) / d w_x
  EXPECT_EQ(R[2].v[1], 1.0);   // d R(0,2) / d w_y
  EXPECT_EQ(R[3].v[2], 1.0);   // d R(1,0) / d w_z
  for (const Jet& r : R)
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(std::isfinite(r.v[k]));
  Jet back[3];
  RotationMatrixToAngleAxis(R, back);
  for (int k = 0; k < 3; ++k)
    for (int m = 0; m < 3; ++m) EXPECT_NEAR(back[k].v[m], k == m ? 1.0 : 0.0, 1e-15);

  const double w[3] = {0.4, -1.1, 0.7};
  const Jet wj[3] = {Jet(w[0], 0), Jet(w[1], 1), Jet(w[2], 2)};
  AngleAxisToRotationMatrix(wj, R);
  const double h = 1e-6;
  for (int m = 0; m < 3; ++m) {
    double wp[3] = {w[0], w[1], w[2]}, wm[3] = {w[0], w[1], w[2]};
    wp[m] += h;
    wm[m] -= h;
    double Rp[9], Rm[9];
    AngleAxisToRotationMatrix(wp, Rp);
    AngleAxisToRotationMatrix(wm, Rm);
    for (int k = 0; k < 9; ++k) EXPECT_NEAR(R[k].v[m], (Rp[k] - Rm[k]) / (2 * h), 1e-9);
  }
}

}  // namespace
}  // namespace dsag::core
