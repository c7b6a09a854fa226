// Residuals of the refinement objective (PROTOCOL.md §4), each a small Ceres
// cost function on few parameter blocks, so that the Jacobian stays sparse and
// automatic differentiation runs on short jets.
//
// Parameterisation. A body rotation is R = C * Exp(w): C is a fixed chart
// centre per joint and frame (the estimate, or an interpolation in a gap) and
// w a 3-vector in its tangent space, starting at 0. That is a chart of SO(3)
// (a manifold's Plus at C), valid for |w| < pi, which refinement never
// approaches; it keeps the parameters Euclidean and the data term nearly
// linear. A finger joint's rotation is R = Exp(theta * a) with a unit axis a
// per track (ceres::SphereManifold<3>) and an angle theta per frame; the three
// joints of a finger share one 3-vector of angles per frame.
//
// Matrices are row-major 3x3 double[9] (core/rotation.h); weights multiply the
// residuals (options.h). Every cost function here is checked against finite
// differences (ceres::GradientChecker) in tests/refine/cost_functions_test.cc,
// and each analytic one against automatic differentiation of its functor.
#pragma once

#include <ceres/cost_function.h>
#include <ceres/sized_cost_function.h>

#include <array>
#include <vector>

#include "core/rotation.h"

namespace dsag::refine {

// Longest root-to-joint chain a position term accepts (SMPL-X fingertips are
// 10 joints deep).
inline constexpr int kMaxChain = 16;

// R = C * Exp(w) with a double chart centre C.
template <typename T>
void ChartRotation(const double* center, const T* w, T* R) {
  T E[9];
  core::AngleAxisToRotationMatrix(w, E);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      R[3 * i + j] =
          center[3 * i] * E[j] + center[3 * i + 1] * E[3 + j] + center[3 * i + 2] * E[6 + j];
}

// Log(Exp(a)^T * D * Exp(b)) for a double D: the tangent-space difference of
// two chart rotations whose centres are related by D = C_a^T C_b.
template <typename T>
void RelativeLog(const double* D, const T* a, const T* b, T* v) {
  T Ea[9], DEb[9], M[9];
  core::AngleAxisToRotationMatrix(a, Ea);
  ChartRotation(D, b, DEb);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      M[3 * i + j] = Ea[i] * DEb[j] + Ea[3 + i] * DEb[3 + j] + Ea[6 + i] * DEb[6 + j];
  core::RotationMatrixToAngleAxis(M, v);
}

// Rotation data term: weight * Log(R_obs^T * C * Exp(w)), 3 residuals on w.
struct RotationDataFunctor {
  double observed_t_center[9];  // R_obs^T * C.
  double weight;

  template <typename T>
  bool operator()(const T* w, T* r) const {
    T M[9];
    ChartRotation(observed_t_center, w, M);
    core::RotationMatrixToAngleAxis(M, r);
    for (int k = 0; k < 3; ++k) r[k] = r[k] * weight;
    return true;
  }
};

// First difference of a rotation in the tangent space:
// weight * Log(R_t^T R_{t+1}), 3 residuals on (w_t, w_{t+1}).
struct RotationVelocityFunctor {
  double center_delta[9];  // C_t^T C_{t+1}.
  double weight;

  template <typename T>
  bool operator()(const T* w0, const T* w1, T* r) const {
    RelativeLog(center_delta, w0, w1, r);
    for (int k = 0; k < 3; ++k) r[k] = r[k] * weight;
    return true;
  }
};

// Second difference in the tangent space:
// weight * (Log(R_t^T R_{t+1}) - Log(R_{t-1}^T R_t)), 3 residuals on
// (w_{t-1}, w_t, w_{t+1}); zero for a rotation at constant angular velocity.
struct RotationAccelerationFunctor {
  double center_delta_prev[9];  // C_{t-1}^T C_t.
  double center_delta_next[9];  // C_t^T C_{t+1}.
  double weight;

  template <typename T>
  bool operator()(const T* wp, const T* w, const T* wn, T* r) const {
    T v0[3], v1[3];
    RelativeLog(center_delta_prev, wp, w, v0);
    RelativeLog(center_delta_next, w, wn, v1);
    for (int k = 0; k < 3; ++k) r[k] = (v1[k] - v0[k]) * weight;
    return true;
  }
};

// Plain first difference of N-vectors (root translation, finger angles):
// weight * (x_{t+1} - x_t). Linear, analytic.
template <int N>
class VelocityCost final : public ceres::SizedCostFunction<N, N, N> {
 public:
  explicit VelocityCost(double weight) : weight_(weight) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    for (int k = 0; k < N; ++k) r[k] = weight_ * (p[1][k] - p[0][k]);
    if (J != nullptr) {
      const double c[2] = {-weight_, weight_};
      for (int b = 0; b < 2; ++b) {
        if (J[b] == nullptr) continue;
        for (int i = 0; i < N * N; ++i) J[b][i] = 0;
        for (int k = 0; k < N; ++k) J[b][k * N + k] = c[b];
      }
    }
    return true;
  }

 private:
  double weight_;
};

// Plain second difference: weight * (x_{t+1} - 2 x_t + x_{t-1}).
template <int N>
class AccelerationCost final : public ceres::SizedCostFunction<N, N, N, N> {
 public:
  explicit AccelerationCost(double weight) : weight_(weight) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    for (int k = 0; k < N; ++k) r[k] = weight_ * (p[2][k] - 2 * p[1][k] + p[0][k]);
    if (J != nullptr) {
      const double c[3] = {weight_, -2 * weight_, weight_};
      for (int b = 0; b < 3; ++b) {
        if (J[b] == nullptr) continue;
        for (int i = 0; i < N * N; ++i) J[b][i] = 0;
        for (int k = 0; k < N; ++k) J[b][k * N + k] = c[b];
      }
    }
    return true;
  }

 private:
  double weight_;
};

// Forward kinematics along one chain root joint -> ... -> parent -> end joint
// at one frame, through core::ForwardKinematics. centers: n*9 chart centres
// of the n chain joints (root joint first); offsets: (n+1)*3, the rest offsets
// of the chain joints then of the end joint; root: 3; omegas[i]: chart
// parameter of chain joint i. Writes the end joint's position x (3) and, when
// dx_dw is not null, the n row-major 3x3 derivatives dx/dw_i
// (= -[x - x_i]x G_i J_r(w_i), G_i the global rotation of chain joint i).
void ChainPosition(int n, const double* centers, const double* offsets, const double* root,
                   const double* const* omegas, double* x, double* dx_dw);

// Right Jacobian of SO(3): Exp(w + dw) ~ Exp(w) Exp(J_r(w) dw). Row-major.
void RightJacobian(const double* w, double* J);

// FK joint-position data term: weight * (x_k - x_observed), 3 residuals on
// [root, w_chain_0, ..., w_chain_{n-1}], analytic derivatives.
class JointPositionCost final : public ceres::CostFunction {
 public:
  // n in [0, kMaxChain] (0: the root joint, on the root translation only);
  // centers n*9; offsets (n+1)*3; target 3.
  JointPositionCost(int n, const double* centers, const double* offsets, const double* target,
                    double weight);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  int n_;
  std::vector<double> centers_;
  std::vector<double> offsets_;
  double target_[3];
  double weight_;
};

// Temporal difference of one joint's FK position over m = 2 (velocity,
// coefficients -1, 1) or m = 3 (acceleration, 1, -2, 1) consecutive frames:
// weight * sum_f coefficient_f * x_k(f), 3 residuals on m blocks of
// [root, w_chain_0, ..., w_chain_{n-1}], frame after frame.
class JointDifferenceCost final : public ceres::CostFunction {
 public:
  // centers: m*n*9 (frame-major); offsets (n+1)*3.
  JointDifferenceCost(int m, int n, const double* centers, const double* offsets, double weight);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  int m_;
  int n_;
  std::vector<double> centers_;
  std::vector<double> offsets_;
  double coefficients_[3];
};

// Single-axis finger rotations, data term: for the three joints i of a
// finger, weight * Log(R_obs_i^T Exp(theta_i a_i)); 9 residuals on
// (a_0, a_1, a_2, theta) with unit axes a_i (3 each) and theta (3).
struct FingerRotationFunctor {
  double observed_t[3][9];  // R_obs_i^T.
  double weight;

  template <typename T>
  bool operator()(const T* a0, const T* a1, const T* a2, const T* theta, T* r) const {
    const T* axes[3] = {a0, a1, a2};
    for (int i = 0; i < 3; ++i) {
      const T aa[3] = {axes[i][0] * theta[i], axes[i][1] * theta[i], axes[i][2] * theta[i]};
      T E[9], M[9];
      core::AngleAxisToRotationMatrix(aa, E);
      for (int u = 0; u < 3; ++u)
        for (int v = 0; v < 3; ++v)
          M[3 * u + v] = observed_t[i][3 * u] * E[v] + observed_t[i][3 * u + 1] * E[3 + v] +
                         observed_t[i][3 * u + 2] * E[6 + v];
      core::RotationMatrixToAngleAxis(M, r + 3 * i);
      for (int k = 0; k < 3; ++k) r[3 * i + k] = r[3 * i + k] * weight;
    }
    return true;
  }
};

// Single-axis finger FK in the wrist frame: the second and third finger
// joints sit at p2 = o1 + L1 o2 and p3 = p2 + L1 L2 o3 with
// L_i = Exp(theta_i a_i); residuals weight * (p2 - q2, p3 - q3), 6 on
// (a_0, a_1, theta). The third joint's rotation moves no joint of smplh52.
struct FingerPositionFunctor {
  double offsets[3][3];  // o1 (wrist frame), o2, o3 (parent frames).
  double targets[2][3];  // q2, q3: observed positions in the observed wrist frame.
  double weight;

  template <typename T>
  bool operator()(const T* a0, const T* a1, const T* theta, T* r) const {
    const T aa0[3] = {a0[0] * theta[0], a0[1] * theta[0], a0[2] * theta[0]};
    const T aa1[3] = {a1[0] * theta[1], a1[1] * theta[1], a1[2] * theta[1]};
    T L1[9], L2[9];
    core::AngleAxisToRotationMatrix(aa0, L1);
    core::AngleAxisToRotationMatrix(aa1, L2);
    const T o2[3] = {T(offsets[1][0]), T(offsets[1][1]), T(offsets[1][2])};
    const T o3[3] = {T(offsets[2][0]), T(offsets[2][1]), T(offsets[2][2])};
    T d2[3], l2o3[3], d3[3];
    core::RotatePoint(L1, o2, d2);
    core::RotatePoint(L2, o3, l2o3);
    core::RotatePoint(L1, l2o3, d3);
    for (int k = 0; k < 3; ++k) {
      const T p2 = offsets[0][k] + d2[k];
      r[k] = (p2 - targets[0][k]) * weight;
      r[3 + k] = (p2 + d3[k] - targets[1][k]) * weight;
    }
    return true;
  }
};

// Finger angle range prior: weight * (theta - hi) above hi, weight * (lo -
// theta) below lo, 0 inside, per angle; 3 residuals on theta (3).
class FingerAnglePriorCost final : public ceres::SizedCostFunction<3, 3> {
 public:
  FingerAnglePriorCost(double lo, double hi, double weight) : lo_(lo), hi_(hi), weight_(weight) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override;

 private:
  double lo_, hi_, weight_;
};

// Finger hinge prior: weight * (a . b), 1 residual on one unit axis a (3),
// b the unit bone direction of that joint. Finger joints bend (and spread)
// about axes across the bone; a component along it is the estimator's twist,
// which a single-axis fit would otherwise partly absorb into the axis.
class FingerAxisPriorCost final : public ceres::SizedCostFunction<1, 3> {
 public:
  FingerAxisPriorCost(const double* bone, double weight);
  bool Evaluate(double const* const* p, double* r, double** J) const override;

 private:
  double bone_[3];
  double weight_;
};

// The rotation terms with analytic derivatives, from the SO(3) Jacobians:
// d Log(A Exp(w)) / dw = J_r^-1(v) J_r(w), v the residual's logarithm. These
// are what the solver uses; the functors above define the same residuals and
// are run through ceres::AutoDiffCostFunction in the tests (and with
// options "derivatives: autodiff") to check them.
class RotationDataCost final : public ceres::SizedCostFunction<3, 3> {
 public:
  // observed, center: row-major rotations. When they are the same numbers
  // (the estimate is its own chart centre, the usual case) the residual is
  // exactly weight * w, and is evaluated as such.
  RotationDataCost(const double* observed, const double* center, double weight);
  bool Evaluate(double const* const* p, double* r, double** J) const override;

 private:
  double observed_t_center_[9];
  double weight_;
  bool identity_;
};

class RotationVelocityCost final : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  RotationVelocityCost(const double* center0, const double* center1, double weight);
  bool Evaluate(double const* const* p, double* r, double** J) const override;

 private:
  double center_delta_[9];
  double weight_;
};

class RotationAccelerationCost final : public ceres::SizedCostFunction<3, 3, 3, 3> {
 public:
  RotationAccelerationCost(const double* center_prev, const double* center,
                           const double* center_next, double weight);
  bool Evaluate(double const* const* p, double* r, double** J) const override;

 private:
  double center_delta_prev_[9];
  double center_delta_next_[9];
  double weight_;
};

class FingerRotationCost final : public ceres::SizedCostFunction<9, 3, 3, 3, 3> {
 public:
  // observed: 3*9, the finger's three observed local rotations.
  FingerRotationCost(const double* observed, double weight);
  bool Evaluate(double const* const* p, double* r, double** J) const override;

 private:
  double observed_t_[3][9];
  double weight_;
};

class FingerPositionCost final : public ceres::SizedCostFunction<6, 3, 3, 3> {
 public:
  // offsets: 3*3 (o1, o2, o3); targets: 2*3 (q2, q3).
  FingerPositionCost(const double* offsets, const double* targets, double weight);
  bool Evaluate(double const* const* p, double* r, double** J) const override;

 private:
  double offsets_[3][3];
  double targets_[2][3];
  double weight_;
};

// Inverse of the right Jacobian at v: J_r(v)^-1, row-major.
void InverseRightJacobian(const double* v, double* J);

// Factories of the rotation terms: analytic derivatives, or automatic ones on
// the functors above when `autodiff` (the AutoDiff instantiations live in one
// translation unit). The caller owns the result.
ceres::CostFunction* NewRotationDataCost(const double* observed, const double* center,
                                         double weight, bool autodiff = false);
ceres::CostFunction* NewRotationVelocityCost(const double* center0, const double* center1,
                                             double weight, bool autodiff = false);
ceres::CostFunction* NewRotationAccelerationCost(const double* center_prev, const double* center,
                                                 const double* center_next, double weight,
                                                 bool autodiff = false);
ceres::CostFunction* NewFingerRotationCost(const double* observed, double weight,
                                           bool autodiff = false);
ceres::CostFunction* NewFingerPositionCost(const double* offsets, const double* targets,
                                           double weight, bool autodiff = false);

}  // namespace dsag::refine
