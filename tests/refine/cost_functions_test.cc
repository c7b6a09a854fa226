#include "refine/cost_functions.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <ceres/sphere_manifold.h>
#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <vector>

#include "core/kinematics.h"
#include "core/rest_template.h"
#include "core/rotation.h"
#include "core/skeleton.h"

namespace dsag::refine {
namespace {

std::vector<double> RowMajor(const Eigen::Matrix3d& R) {
  std::vector<double> out(9);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out[3 * i + j] = R(i, j);
  return out;
}

Eigen::Matrix3d FromRowMajor(const double* R) {
  Eigen::Matrix3d M;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) M(i, j) = R[3 * i + j];
  return M;
}

class CostTest : public ::testing::Test {
 protected:
  Eigen::Vector3d RandomVector(double scale) {
    std::normal_distribution<double> n(0, scale);
    return Eigen::Vector3d(n(rng_), n(rng_), n(rng_));
  }
  std::vector<double> RandomRotation(double scale = 1.0) {
    return RowMajor(core::AngleAxisToRotationMatrix(RandomVector(scale)));
  }
  std::vector<double> Vec(const Eigen::Vector3d& v) { return {v[0], v[1], v[2]}; }

  // Probes `cost` at `blocks` against central differences.
  void ExpectGradientsMatch(const ceres::CostFunction& cost,
                            std::vector<std::vector<double>>& blocks,
                            const std::vector<const ceres::Manifold*>* manifolds = nullptr,
                            double precision = 1e-6) {
    ceres::NumericDiffOptions nd;
    ceres::GradientChecker checker(&cost, manifolds, nd);
    std::vector<double*> ptrs;
    for (auto& b : blocks) ptrs.push_back(b.data());
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(ptrs.data(), precision, &results)) << results.error_log;
    EXPECT_TRUE(results.return_value);
  }

  std::mt19937 rng_{7};
};

// Evaluates a cost with Jacobians at `blocks`.
struct Evaluation {
  std::vector<double> residuals;
  std::vector<std::vector<double>> jacobians;
};

Evaluation Evaluate(const ceres::CostFunction& cost,
                    const std::vector<std::vector<double>>& blocks) {
  Evaluation e;
  e.residuals.resize(cost.num_residuals());
  std::vector<const double*> ptrs;
  std::vector<double*> jac;
  for (size_t b = 0; b < blocks.size(); ++b) {
    ptrs.push_back(blocks[b].data());
    e.jacobians.emplace_back(cost.num_residuals() * cost.parameter_block_sizes()[b]);
  }
  for (auto& j : e.jacobians) jac.push_back(j.data());
  EXPECT_TRUE(cost.Evaluate(ptrs.data(), e.residuals.data(), jac.data()));
  return e;
}

// The analytic and the automatically differentiated version of one term
// agree to rounding.
void ExpectSameAsAutodiff(const ceres::CostFunction& analytic, const ceres::CostFunction& autodiff,
                          const std::vector<std::vector<double>>& blocks) {
  const Evaluation a = Evaluate(analytic, blocks);
  const Evaluation b = Evaluate(autodiff, blocks);
  for (size_t i = 0; i < a.residuals.size(); ++i)
    EXPECT_NEAR(a.residuals[i], b.residuals[i], 1e-12);
  for (size_t k = 0; k < a.jacobians.size(); ++k)
    for (size_t i = 0; i < a.jacobians[k].size(); ++i)
      EXPECT_NEAR(a.jacobians[k][i], b.jacobians[k][i], 1e-9 * (1 + std::abs(b.jacobians[k][i])))
          << "block " << k << " entry " << i;
}

TEST_F(CostTest, RotationDataIsZeroAtTheEstimateAndTheGeodesicElsewhere) {
  const std::vector<double> R = RandomRotation();
  std::unique_ptr<ceres::CostFunction> cost(NewRotationDataCost(R.data(), R.data(), 2.0));
  double w[3] = {0, 0, 0};
  const double* params[1] = {w};
  double r[3];
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  for (double v : r) EXPECT_NEAR(v, 0, 1e-15);
  // With the centre at the estimate the residual is 2 * w exactly.
  w[0] = 0.1;
  w[1] = -0.2;
  w[2] = 0.3;
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(r[k], 2 * w[k], 1e-12);
}

TEST_F(CostTest, RotationDataGradientMatchesFiniteDifferences) {
  // Centres within about a radian of the estimate, the regime of refinement
  // (near pi the logarithm itself is ill conditioned for finite differences).
  for (int trial = 0; trial < 5; ++trial) {
    const std::vector<double> obs = RandomRotation();
    const std::vector<double> center =
        RowMajor(FromRowMajor(obs.data()) * core::AngleAxisToRotationMatrix(RandomVector(0.5)));
    std::unique_ptr<ceres::CostFunction> cost(NewRotationDataCost(obs.data(), center.data(), 3.0));
    std::vector<std::vector<double>> blocks = {Vec(RandomVector(0.4))};
    ExpectGradientsMatch(*cost, blocks);
  }
}

TEST_F(CostTest, RotationVelocityMeasuresTheRelativeRotation) {
  const std::vector<double> C0 = RandomRotation();
  const Eigen::Vector3d step(0.05, -0.02, 0.03);
  const std::vector<double> C1 =
      RowMajor(FromRowMajor(C0.data()) * core::AngleAxisToRotationMatrix(step));
  std::unique_ptr<ceres::CostFunction> cost(NewRotationVelocityCost(C0.data(), C1.data(), 10.0));
  double w0[3] = {0, 0, 0}, w1[3] = {0, 0, 0};
  const double* params[2] = {w0, w1};
  double r[3];
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(r[k], 10.0 * step[k], 1e-12);
  std::vector<std::vector<double>> blocks = {Vec(RandomVector(0.3)), Vec(RandomVector(0.3))};
  ExpectGradientsMatch(*cost, blocks);
}

TEST_F(CostTest, RotationAccelerationVanishesAtConstantAngularVelocity) {
  const Eigen::Matrix3d C0 = FromRowMajor(RandomRotation().data());
  const Eigen::Matrix3d step = core::AngleAxisToRotationMatrix(Eigen::Vector3d(0.1, 0.2, -0.05));
  const std::vector<double> c0 = RowMajor(C0), c1 = RowMajor(C0 * step),
                            c2 = RowMajor(C0 * step * step);
  std::unique_ptr<ceres::CostFunction> cost(
      NewRotationAccelerationCost(c0.data(), c1.data(), c2.data(), 5.0));
  double w[3][3] = {};
  const double* params[3] = {w[0], w[1], w[2]};
  double r[3];
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  for (double v : r) EXPECT_NEAR(v, 0, 1e-12);
  // A kick at the middle frame is seen.
  w[1][2] = 0.1;
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  EXPECT_GT(std::abs(r[0]) + std::abs(r[1]) + std::abs(r[2]), 0.5);
  std::vector<std::vector<double>> blocks = {Vec(RandomVector(0.3)), Vec(RandomVector(0.3)),
                                             Vec(RandomVector(0.3))};
  ExpectGradientsMatch(*cost, blocks);
}

TEST_F(CostTest, PlainDifferencesHaveExactJacobians) {
  VelocityCost<3> velocity(2.0);
  AccelerationCost<3> acceleration(3.0);
  std::vector<std::vector<double>> two = {{1, 2, 3}, {1.5, 1, 4}};
  std::vector<std::vector<double>> three = {{1, 2, 3}, {1.5, 1, 4}, {0, 0, 1}};
  ExpectGradientsMatch(velocity, two);
  ExpectGradientsMatch(acceleration, three);
  const double* p3[3] = {three[0].data(), three[1].data(), three[2].data()};
  double r[3];
  ASSERT_TRUE(acceleration.Evaluate(p3, r, nullptr));
  EXPECT_DOUBLE_EQ(r[0], 3.0 * (0 - 3.0 + 1));
  EXPECT_DOUBLE_EQ(r[2], 3.0 * (1 - 8 + 3));
}

TEST_F(CostTest, RightJacobianLinearisesTheExponential) {
  const Eigen::Vector3d w = RandomVector(0.8);
  const Eigen::Vector3d dw = RandomVector(1e-6);
  double J[9];
  RightJacobian(w.data(), J);
  const Eigen::Matrix3d lhs = core::AngleAxisToRotationMatrix(Eigen::Vector3d(w + dw));
  const Eigen::Matrix3d rhs =
      core::AngleAxisToRotationMatrix(w) * core::AngleAxisToRotationMatrix(FromRowMajor(J) * dw);
  EXPECT_LT((lhs - rhs).norm(), 1e-10);
  // And near zero it is the identity.
  const double z[3] = {0, 0, 0};
  RightJacobian(z, J);
  EXPECT_TRUE(FromRowMajor(J).isApprox(Eigen::Matrix3d::Identity(), 1e-15));
}

// The chain of ancestors of one joint of a skeleton.
struct Chain {
  std::vector<int> joints;  // Chain joints, root first.
  int end = 0;
};

Chain ChainTo(const core::Skeleton& s, int end_name_index) {
  Chain c;
  c.end = end_name_index;
  for (int p = s.parents[c.end]; p >= 0; p = s.parents[p]) c.joints.insert(c.joints.begin(), p);
  return c;
}

TEST_F(CostTest, JointPositionEqualsCoreForwardKinematics) {
  const core::Skeleton s = core::MakeSkeleton(core::Topology::kSmplh52);
  const int J = s.num_joints();
  const std::vector<double> offsets = core::RestOffsets(s);
  // Random pose, as centres times random chart parameters.
  std::vector<double> centers, omegas, local(J * 9);
  for (int j = 0; j < J; ++j) {
    const std::vector<double> C = RandomRotation(0.5);
    const Eigen::Vector3d w = RandomVector(0.2);
    centers.insert(centers.end(), C.begin(), C.end());
    omegas.insert(omegas.end(), w.data(), w.data() + 3);
    const std::vector<double> L =
        RowMajor(FromRowMajor(C.data()) * core::AngleAxisToRotationMatrix(w));
    std::copy(L.begin(), L.end(), local.begin() + 9 * j);
  }
  const double root[3] = {0.3, 0.9, 2.1};
  std::vector<double> positions(J * 3);
  core::ForwardKinematicsMatrices(s.parents, 1, local.data(), offsets.data(), root,
                                  positions.data());
  for (int end : {0, 4, 20, s.Find("left_index3"), s.Find("right_thumb2")}) {
    const Chain c = ChainTo(s, end);
    const int n = static_cast<int>(c.joints.size());
    std::vector<double> cc, off;
    std::vector<std::vector<double>> blocks = {{root[0], root[1], root[2]}};
    for (int j : c.joints) {
      cc.insert(cc.end(), centers.begin() + 9 * j, centers.begin() + 9 * j + 9);
      off.insert(off.end(), offsets.begin() + 3 * j, offsets.begin() + 3 * j + 3);
      blocks.push_back({omegas[3 * j], omegas[3 * j + 1], omegas[3 * j + 2]});
    }
    off.insert(off.end(), offsets.begin() + 3 * end, offsets.begin() + 3 * end + 3);
    const double zero[3] = {0, 0, 0};
    JointPositionCost cost(n, cc.data(), off.data(), zero, 1.0);
    std::vector<const double*> ptrs;
    for (auto& b : blocks) ptrs.push_back(b.data());
    double r[3];
    ASSERT_TRUE(cost.Evaluate(ptrs.data(), r, nullptr));
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(r[k], positions[3 * end + k], 1e-12) << end;
    ExpectGradientsMatch(cost, blocks);
  }
}

TEST_F(CostTest, JointDifferenceGradientMatchesFiniteDifferences) {
  const core::Skeleton s = core::MakeSkeleton(core::Topology::kSmplh52);
  const std::vector<double> offsets = core::RestOffsets(s);
  const Chain c = ChainTo(s, s.Find("left_wrist"));
  const int n = static_cast<int>(c.joints.size());
  std::vector<double> off;
  for (int j : c.joints)
    off.insert(off.end(), offsets.begin() + 3 * j, offsets.begin() + 3 * j + 3);
  off.insert(off.end(), offsets.begin() + 3 * c.end, offsets.begin() + 3 * c.end + 3);
  for (int m : {2, 3}) {
    std::vector<double> centers;
    std::vector<std::vector<double>> blocks;
    for (int f = 0; f < m; ++f) {
      blocks.push_back(Vec(RandomVector(1.0)));
      for (int i = 0; i < n; ++i) {
        const std::vector<double> C = RandomRotation(0.5);
        centers.insert(centers.end(), C.begin(), C.end());
        blocks.push_back(Vec(RandomVector(0.2)));
      }
    }
    JointDifferenceCost cost(m, n, centers.data(), off.data(), 4.0);
    ExpectGradientsMatch(cost, blocks);
  }
  // Identical frames give a zero difference.
  std::vector<double> centers;
  std::vector<std::vector<double>> blocks;
  const std::vector<double> C = RandomRotation(0.5);
  for (int f = 0; f < 3; ++f) {
    blocks.push_back({0.1, 0.2, 0.3});
    for (int i = 0; i < n; ++i) {
      centers.insert(centers.end(), C.begin(), C.end());
      blocks.push_back({0.01, 0.02, 0.03});
    }
  }
  JointDifferenceCost cost(3, n, centers.data(), off.data(), 4.0);
  std::vector<const double*> ptrs;
  for (auto& b : blocks) ptrs.push_back(b.data());
  double r[3];
  ASSERT_TRUE(cost.Evaluate(ptrs.data(), r, nullptr));
  for (double v : r) EXPECT_NEAR(v, 0, 1e-14);
}

TEST_F(CostTest, FingerRotationIsZeroOnTheHingeAndHasCorrectGradients) {
  std::vector<std::vector<double>> blocks;
  std::vector<double> observed;
  const double theta[3] = {0.3, 0.7, -0.2};
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d a = RandomVector(1.0).normalized();
    blocks.push_back(Vec(a));
    const std::vector<double> R =
        RowMajor(core::AngleAxisToRotationMatrix(Eigen::Vector3d(a * theta[i])));
    observed.insert(observed.end(), R.begin(), R.end());
  }
  blocks.push_back({theta[0], theta[1], theta[2]});
  std::unique_ptr<ceres::CostFunction> cost(NewFingerRotationCost(observed.data(), 2.0));
  std::vector<const double*> ptrs;
  for (auto& b : blocks) ptrs.push_back(b.data());
  double r[9];
  ASSERT_TRUE(cost->Evaluate(ptrs.data(), r, nullptr));
  for (double v : r) EXPECT_NEAR(v, 0, 1e-12);
  // Away from the solution, with the axes on the sphere manifold.
  for (int i = 0; i < 3; ++i) {
    blocks[i] = Vec((Eigen::Vector3d(blocks[i].data()) + RandomVector(0.2)).normalized());
    blocks[3][i] += 0.1;
  }
  ceres::SphereManifold<3> sphere;
  const std::vector<const ceres::Manifold*> manifolds = {&sphere, &sphere, &sphere, nullptr};
  ExpectGradientsMatch(*cost, blocks, &manifolds);
}

TEST_F(CostTest, FingerPositionMatchesTheChainAndHasCorrectGradients) {
  const double offsets[9] = {0.09, 0.0, 0.01, 0.04, 0, 0, 0.03, 0, 0};
  const Eigen::Vector3d a0 = RandomVector(1).normalized(), a1 = RandomVector(1).normalized();
  const double theta[3] = {0.5, 0.8, 0.1};
  const Eigen::Matrix3d L1 = core::AngleAxisToRotationMatrix(Eigen::Vector3d(a0 * theta[0]));
  const Eigen::Matrix3d L2 = core::AngleAxisToRotationMatrix(Eigen::Vector3d(a1 * theta[1]));
  const Eigen::Vector3d o1(offsets), o2(offsets + 3), o3(offsets + 6);
  const Eigen::Vector3d p2 = o1 + L1 * o2, p3 = p2 + L1 * L2 * o3;
  const double targets[6] = {p2[0], p2[1], p2[2], p3[0], p3[1], p3[2]};
  std::unique_ptr<ceres::CostFunction> cost(NewFingerPositionCost(offsets, targets, 100.0));
  std::vector<std::vector<double>> blocks = {Vec(a0), Vec(a1), {theta[0], theta[1], theta[2]}};
  std::vector<const double*> ptrs;
  for (auto& b : blocks) ptrs.push_back(b.data());
  double r[6];
  ASSERT_TRUE(cost->Evaluate(ptrs.data(), r, nullptr));
  for (double v : r) EXPECT_NEAR(v, 0, 1e-12);
  blocks[2][0] += 0.2;
  blocks[0] = Vec((a0 + RandomVector(0.2)).normalized());
  ceres::SphereManifold<3> sphere;
  const std::vector<const ceres::Manifold*> manifolds = {&sphere, &sphere, nullptr};
  ExpectGradientsMatch(*cost, blocks, &manifolds);
}

TEST_F(CostTest, FingerAxisPriorMeasuresTheAxisAlongTheBone) {
  const double bone[3] = {2, 0, 0};  // Normalised inside.
  FingerAxisPriorCost prior(bone, 5.0);
  std::vector<std::vector<double>> blocks = {Vec(Eigen::Vector3d(0.6, 0.8, 0))};
  const double* p[1] = {blocks[0].data()};
  double r[1];
  ASSERT_TRUE(prior.Evaluate(p, r, nullptr));
  EXPECT_NEAR(r[0], 5.0 * 0.6, 1e-15);
  ceres::SphereManifold<3> sphere;
  const std::vector<const ceres::Manifold*> manifolds = {&sphere};
  ExpectGradientsMatch(prior, blocks, &manifolds);
}

TEST_F(CostTest, FingerAnglePriorPenalisesOnlyOutsideTheRange) {
  FingerAnglePriorCost prior(-0.5, 1.5, 10.0);
  std::vector<std::vector<double>> blocks = {{-0.7, 0.2, 1.9}};
  const double* p[1] = {blocks[0].data()};
  double r[3];
  ASSERT_TRUE(prior.Evaluate(p, r, nullptr));
  EXPECT_NEAR(r[0], 10.0 * 0.2, 1e-12);
  EXPECT_EQ(r[1], 0.0);
  EXPECT_NEAR(r[2], 10.0 * 0.4, 1e-12);
  ExpectGradientsMatch(prior, blocks);
}

TEST_F(CostTest, AnalyticRotationTermsEqualAutodiff) {
  for (int trial = 0; trial < 4; ++trial) {
    const std::vector<double> c0 = RandomRotation(), c1 = RandomRotation(0.3),
                              c2 = RandomRotation(0.3);
    const std::vector<double> obs =
        RowMajor(FromRowMajor(c1.data()) * core::AngleAxisToRotationMatrix(RandomVector(0.4)));
    std::vector<std::vector<double>> one = {Vec(RandomVector(0.3))};
    std::vector<std::vector<double>> two = {Vec(RandomVector(0.3)), Vec(RandomVector(0.3))};
    std::vector<std::vector<double>> three = {Vec(RandomVector(0.3)), Vec(RandomVector(0.3)),
                                              Vec(RandomVector(0.3))};
    // Neighbouring centres a small step apart, as consecutive frames are.
    const std::vector<double> n1 =
        RowMajor(FromRowMajor(c0.data()) * core::AngleAxisToRotationMatrix(RandomVector(0.1)));
    const std::vector<double> n2 =
        RowMajor(FromRowMajor(n1.data()) * core::AngleAxisToRotationMatrix(RandomVector(0.1)));
    std::unique_ptr<ceres::CostFunction> a(NewRotationDataCost(obs.data(), c1.data(), 3, false));
    std::unique_ptr<ceres::CostFunction> b(NewRotationDataCost(obs.data(), c1.data(), 3, true));
    ExpectSameAsAutodiff(*a, *b, one);
    ExpectGradientsMatch(*a, one);
    a.reset(NewRotationVelocityCost(c0.data(), n1.data(), 2, false));
    b.reset(NewRotationVelocityCost(c0.data(), n1.data(), 2, true));
    ExpectSameAsAutodiff(*a, *b, two);
    ExpectGradientsMatch(*a, two);
    a.reset(NewRotationAccelerationCost(c0.data(), n1.data(), n2.data(), 5, false));
    b.reset(NewRotationAccelerationCost(c0.data(), n1.data(), n2.data(), 5, true));
    ExpectSameAsAutodiff(*a, *b, three);
    ExpectGradientsMatch(*a, three);
  }
}

TEST_F(CostTest, AnalyticFingerTermsEqualAutodiff) {
  ceres::SphereManifold<3> sphere;
  for (int trial = 0; trial < 4; ++trial) {
    std::vector<double> observed;
    for (int i = 0; i < 3; ++i) {
      const std::vector<double> R = RandomRotation(0.6);
      observed.insert(observed.end(), R.begin(), R.end());
    }
    std::vector<std::vector<double>> blocks;
    for (int i = 0; i < 3; ++i) blocks.push_back(Vec(RandomVector(1).normalized()));
    blocks.push_back(Vec(RandomVector(0.6)));
    std::unique_ptr<ceres::CostFunction> a(NewFingerRotationCost(observed.data(), 4, false));
    std::unique_ptr<ceres::CostFunction> b(NewFingerRotationCost(observed.data(), 4, true));
    ExpectSameAsAutodiff(*a, *b, blocks);
    const std::vector<const ceres::Manifold*> m4 = {&sphere, &sphere, &sphere, nullptr};
    ExpectGradientsMatch(*a, blocks, &m4);

    const double offsets[9] = {0.09, 0.01, 0.02, 0.04, 0.002, 0, 0.03, 0, 0.001};
    const double targets[6] = {0.12, 0.02, 0.0, 0.15, 0.03, -0.01};
    std::vector<std::vector<double>> pblocks = {blocks[0], blocks[1], blocks[3]};
    a.reset(NewFingerPositionCost(offsets, targets, 50, false));
    b.reset(NewFingerPositionCost(offsets, targets, 50, true));
    ExpectSameAsAutodiff(*a, *b, pblocks);
    const std::vector<const ceres::Manifold*> m3 = {&sphere, &sphere, nullptr};
    ExpectGradientsMatch(*a, pblocks, &m3);
  }
}

TEST_F(CostTest, InverseRightJacobianInvertsTheRightJacobian) {
  for (double scale : {1e-6, 0.3, 1.5, 2.8}) {
    const Eigen::Vector3d v = RandomVector(1).normalized() * scale;
    double J[9], Jinv[9];
    RightJacobian(v.data(), J);
    InverseRightJacobian(v.data(), Jinv);
    EXPECT_TRUE((FromRowMajor(J) * FromRowMajor(Jinv)).isApprox(Eigen::Matrix3d::Identity(), 1e-12))
        << scale;
  }
}

}  // namespace
}  // namespace dsag::refine
