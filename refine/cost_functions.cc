#include "refine/cost_functions.h"

#include <ceres/autodiff_cost_function.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/error.h"
#include "core/kinematics.h"

namespace dsag::refine {
namespace {

void Transpose(const double* A, double* At) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) At[3 * j + i] = A[3 * i + j];
}

// C = A^T * B.
void TransposeMultiply(const double* A, const double* B, double* C) {
  double At[9];
  Transpose(A, At);
  core::MultiplyRotations(At, B, C);
}

void CheckChain(int n) {
  if (n < 0 || n > kMaxChain)
    throw core::UsageError("refine: chain length " + std::to_string(n) + " outside [0, " +
                           std::to_string(kMaxChain) + "]");
}

}  // namespace

void RightJacobian(const double* w, double* J) {
  const double t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
  double a, b;  // a = (1 - cos t) / t^2, b = (t - sin t) / t^3.
  if (t2 > 1e-8) {
    const double t = std::sqrt(t2);
    a = (1 - std::cos(t)) / t2;
    b = (t - std::sin(t)) / (t2 * t);
  } else {
    a = 0.5 - t2 / 24;
    b = 1.0 / 6 - t2 / 120;
  }
  const double K[9] = {0, -w[2], w[1], w[2], 0, -w[0], -w[1], w[0], 0};
  double K2[9];
  core::MultiplyRotations(K, K, K2);
  for (int i = 0; i < 9; ++i) J[i] = -a * K[i] + b * K2[i];
  J[0] += 1;
  J[4] += 1;
  J[8] += 1;
}

void ChainPosition(int n, const double* centers, const double* offsets, const double* root,
                   const double* const* omegas, double* x, double* dx_dw) {
  int parents[kMaxChain + 1];
  double local[(kMaxChain + 1) * 9];
  double global[(kMaxChain + 1) * 9];
  double pos[(kMaxChain + 1) * 3];
  parents[0] = -1;
  for (int i = 1; i <= n; ++i) parents[i] = i - 1;
  for (int i = 0; i < n; ++i) ChartRotation(centers + 9 * i, omegas[i], local + 9 * i);
  // The end joint's own rotation moves nothing in its position.
  static constexpr double kIdentity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::memcpy(local + 9 * n, kIdentity, sizeof(kIdentity));
  core::ForwardKinematics(parents, n + 1, local, offsets, root, global, pos);
  for (int k = 0; k < 3; ++k) x[k] = pos[3 * n + k];
  if (dx_dw == nullptr) return;
  for (int i = 0; i < n; ++i) {
    const double d[3] = {x[0] - pos[3 * i], x[1] - pos[3 * i + 1], x[2] - pos[3 * i + 2]};
    const double S[9] = {0, -d[2], d[1], d[2], 0, -d[0], -d[1], d[0], 0};
    double Jr[9], SG[9];
    RightJacobian(omegas[i], Jr);
    core::MultiplyRotations(S, global + 9 * i, SG);
    double* out = dx_dw + 9 * i;
    core::MultiplyRotations(SG, Jr, out);
    for (int k = 0; k < 9; ++k) out[k] = -out[k];
  }
}

JointPositionCost::JointPositionCost(int n, const double* centers, const double* offsets,
                                     const double* target, double weight)
    : n_(n),
      centers_(centers, centers + 9 * n),
      offsets_(offsets, offsets + 3 * (n + 1)),
      weight_(weight) {
  CheckChain(n);
  for (int k = 0; k < 3; ++k) target_[k] = target[k];
  set_num_residuals(3);
  mutable_parameter_block_sizes()->assign(n + 1, 3);
}

bool JointPositionCost::Evaluate(double const* const* parameters, double* residuals,
                                 double** jacobians) const {
  double x[3];
  double dx[kMaxChain * 9];
  const bool want = jacobians != nullptr;
  ChainPosition(n_, centers_.data(), offsets_.data(), parameters[0], parameters + 1, x,
                want ? dx : nullptr);
  for (int k = 0; k < 3; ++k) residuals[k] = weight_ * (x[k] - target_[k]);
  if (!want) return true;
  if (jacobians[0] != nullptr) {
    for (int k = 0; k < 9; ++k) jacobians[0][k] = 0;
    for (int k = 0; k < 3; ++k) jacobians[0][4 * k] = weight_;
  }
  for (int i = 0; i < n_; ++i)
    if (jacobians[1 + i] != nullptr)
      for (int k = 0; k < 9; ++k) jacobians[1 + i][k] = weight_ * dx[9 * i + k];
  return true;
}

JointDifferenceCost::JointDifferenceCost(int m, int n, const double* centers, const double* offsets,
                                         double weight)
    : m_(m),
      n_(n),
      centers_(centers, centers + 9 * m * n),
      offsets_(offsets, offsets + 3 * (n + 1)) {
  CheckChain(n);
  if (m == 2) {
    coefficients_[0] = -weight;
    coefficients_[1] = weight;
    coefficients_[2] = 0;
  } else if (m == 3) {
    coefficients_[0] = weight;
    coefficients_[1] = -2 * weight;
    coefficients_[2] = weight;
  } else {
    throw core::UsageError("refine: JointDifferenceCost needs 2 or 3 frames, got " +
                           std::to_string(m));
  }
  set_num_residuals(3);
  mutable_parameter_block_sizes()->assign(m * (n + 1), 3);
}

bool JointDifferenceCost::Evaluate(double const* const* parameters, double* residuals,
                                   double** jacobians) const {
  for (int k = 0; k < 3; ++k) residuals[k] = 0;
  double dx[kMaxChain * 9];
  for (int f = 0; f < m_; ++f) {
    const int base = f * (n_ + 1);
    const double c = coefficients_[f];
    const bool want = jacobians != nullptr;
    double x[3];
    ChainPosition(n_, centers_.data() + 9 * n_ * f, offsets_.data(), parameters[base],
                  parameters + base + 1, x, want ? dx : nullptr);
    for (int k = 0; k < 3; ++k) residuals[k] += c * x[k];
    if (!want) continue;
    if (jacobians[base] != nullptr) {
      for (int k = 0; k < 9; ++k) jacobians[base][k] = 0;
      for (int k = 0; k < 3; ++k) jacobians[base][4 * k] = c;
    }
    for (int i = 0; i < n_; ++i)
      if (jacobians[base + 1 + i] != nullptr)
        for (int k = 0; k < 9; ++k) jacobians[base + 1 + i][k] = c * dx[9 * i + k];
  }
  return true;
}

FingerAxisPriorCost::FingerAxisPriorCost(const double* bone, double weight) : weight_(weight) {
  const double n = std::sqrt(bone[0] * bone[0] + bone[1] * bone[1] + bone[2] * bone[2]);
  for (int k = 0; k < 3; ++k) bone_[k] = n > 0 ? bone[k] / n : 0.0;
}

bool FingerAxisPriorCost::Evaluate(double const* const* p, double* r, double** J) const {
  r[0] = weight_ * (p[0][0] * bone_[0] + p[0][1] * bone_[1] + p[0][2] * bone_[2]);
  if (J != nullptr && J[0] != nullptr)
    for (int k = 0; k < 3; ++k) J[0][k] = weight_ * bone_[k];
  return true;
}

bool FingerAnglePriorCost::Evaluate(double const* const* p, double* r, double** J) const {
  double d[3];
  for (int k = 0; k < 3; ++k) {
    const double t = p[0][k];
    if (t > hi_) {
      r[k] = weight_ * (t - hi_);
      d[k] = weight_;
    } else if (t < lo_) {
      r[k] = weight_ * (lo_ - t);
      d[k] = -weight_;
    } else {
      r[k] = 0;
      d[k] = 0;
    }
  }
  if (J != nullptr && J[0] != nullptr) {
    for (int k = 0; k < 9; ++k) J[0][k] = 0;
    for (int k = 0; k < 3; ++k) J[0][4 * k] = d[k];
  }
  return true;
}

void InverseRightJacobian(const double* v, double* J) {
  const double t2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
  double c;  // 1/t^2 - (1 + cos t) / (2 t sin t).
  if (t2 < 1e-8) {
    c = 1.0 / 12 + t2 / 720;
  } else {
    const double t = std::sqrt(t2);
    // At t = pi the logarithm itself is singular; keep the value finite.
    const double s = std::max(std::sin(t), 1e-12);
    c = 1 / t2 - (1 + std::cos(t)) / (2 * t * s);
  }
  const double K[9] = {0, -v[2], v[1], v[2], 0, -v[0], -v[1], v[0], 0};
  double K2[9];
  core::MultiplyRotations(K, K, K2);
  for (int i = 0; i < 9; ++i) J[i] = 0.5 * K[i] + c * K2[i];
  J[0] += 1;
  J[4] += 1;
  J[8] += 1;
}

namespace {

// v = Log(Exp(a)^T D Exp(b)) and, when not null, Ja = dv/da and Jb = dv/db:
// Jb = J_r^-1(v) J_r(b), Ja = -J_r^-1(v) X^T J_r(a)^T with X = D Exp(b)
// (perturbing a moves Exp(-a) on the left; X carries it to the right).
void RelativeLogWithJacobians(const double* D, const double* a, const double* b, double* v,
                              double* Ja, double* Jb) {
  double Ea[9], Eb[9], X[9], M[9];
  core::AngleAxisToRotationMatrix(b, Eb);
  core::MultiplyRotations(D, Eb, X);
  if (a != nullptr) {
    core::AngleAxisToRotationMatrix(a, Ea);
    TransposeMultiply(Ea, X, M);
  } else {
    std::memcpy(M, X, sizeof(M));
  }
  core::RotationMatrixToAngleAxis(M, v);
  if (Ja == nullptr && Jb == nullptr) return;
  double Jinv[9];
  InverseRightJacobian(v, Jinv);
  if (Jb != nullptr) {
    double Jr[9];
    RightJacobian(b, Jr);
    core::MultiplyRotations(Jinv, Jr, Jb);
  }
  if (Ja != nullptr) {
    double Jr[9], JrT[9], Xt[9], T1[9];
    RightJacobian(a, Jr);
    Transpose(Jr, JrT);
    Transpose(X, Xt);
    core::MultiplyRotations(Jinv, Xt, T1);
    core::MultiplyRotations(T1, JrT, Ja);
    for (int i = 0; i < 9; ++i) Ja[i] = -Ja[i];
  }
}

void Scale(double w, const double* in, double* out, int n) {
  for (int i = 0; i < n; ++i) out[i] = w * in[i];
}

}  // namespace

RotationDataCost::RotationDataCost(const double* observed, const double* center, double weight)
    : weight_(weight), identity_(std::memcmp(observed, center, 9 * sizeof(double)) == 0) {
  TransposeMultiply(observed, center, observed_t_center_);
}

bool RotationDataCost::Evaluate(double const* const* p, double* r, double** J) const {
  const bool want = J != nullptr && J[0] != nullptr;
  if (identity_) {
    // Log(Exp(w)) = w for |w| < pi, the whole domain of the chart.
    Scale(weight_, p[0], r, 3);
    if (want) {
      std::fill(J[0], J[0] + 9, 0.0);
      J[0][0] = J[0][4] = J[0][8] = weight_;
    }
    return true;
  }
  double v[3], Jw[9];
  RelativeLogWithJacobians(observed_t_center_, nullptr, p[0], v, nullptr, want ? Jw : nullptr);
  Scale(weight_, v, r, 3);
  if (want) Scale(weight_, Jw, J[0], 9);
  return true;
}

RotationVelocityCost::RotationVelocityCost(const double* center0, const double* center1,
                                           double weight)
    : weight_(weight) {
  TransposeMultiply(center0, center1, center_delta_);
}

bool RotationVelocityCost::Evaluate(double const* const* p, double* r, double** J) const {
  double v[3], Ja[9], Jb[9];
  const bool want = J != nullptr;
  RelativeLogWithJacobians(center_delta_, p[0], p[1], v, want ? Ja : nullptr, want ? Jb : nullptr);
  Scale(weight_, v, r, 3);
  if (want) {
    if (J[0] != nullptr) Scale(weight_, Ja, J[0], 9);
    if (J[1] != nullptr) Scale(weight_, Jb, J[1], 9);
  }
  return true;
}

RotationAccelerationCost::RotationAccelerationCost(const double* center_prev, const double* center,
                                                   const double* center_next, double weight)
    : weight_(weight) {
  TransposeMultiply(center_prev, center, center_delta_prev_);
  TransposeMultiply(center, center_next, center_delta_next_);
}

bool RotationAccelerationCost::Evaluate(double const* const* p, double* r, double** J) const {
  double v0[3], v1[3], J0a[9], J0b[9], J1a[9], J1b[9];
  const bool want = J != nullptr;
  RelativeLogWithJacobians(center_delta_prev_, p[0], p[1], v0, want ? J0a : nullptr,
                           want ? J0b : nullptr);
  RelativeLogWithJacobians(center_delta_next_, p[1], p[2], v1, want ? J1a : nullptr,
                           want ? J1b : nullptr);
  for (int k = 0; k < 3; ++k) r[k] = weight_ * (v1[k] - v0[k]);
  if (want) {
    if (J[0] != nullptr) Scale(-weight_, J0a, J[0], 9);
    if (J[1] != nullptr)
      for (int i = 0; i < 9; ++i) J[1][i] = weight_ * (J1a[i] - J0b[i]);
    if (J[2] != nullptr) Scale(weight_, J1b, J[2], 9);
  }
  return true;
}

FingerRotationCost::FingerRotationCost(const double* observed, double weight) : weight_(weight) {
  for (int i = 0; i < 3; ++i) Transpose(observed + 9 * i, observed_t_[i]);
}

bool FingerRotationCost::Evaluate(double const* const* p, double* r, double** J) const {
  const double* theta = p[3];
  const bool want = J != nullptr;
  if (want) {
    for (int b = 0; b < 4; ++b)
      if (J[b] != nullptr) std::fill(J[b], J[b] + 27, 0.0);
  }
  for (int i = 0; i < 3; ++i) {
    const double* a = p[i];
    const double phi[3] = {a[0] * theta[i], a[1] * theta[i], a[2] * theta[i]};
    double v[3], Jphi[9];
    RelativeLogWithJacobians(observed_t_[i], nullptr, phi, v, nullptr, want ? Jphi : nullptr);
    Scale(weight_, v, r + 3 * i, 3);
    if (!want) continue;
    // phi = theta_i a_i: d/da_i = theta_i dv/dphi, d/dtheta_i = dv/dphi a_i.
    for (int row = 0; row < 3; ++row) {
      const double* g = Jphi + 3 * row;
      if (J[i] != nullptr)
        for (int col = 0; col < 3; ++col)
          J[i][(3 * i + row) * 3 + col] = weight_ * theta[i] * g[col];
      if (J[3] != nullptr)
        J[3][(3 * i + row) * 3 + i] = weight_ * (g[0] * a[0] + g[1] * a[1] + g[2] * a[2]);
    }
  }
  return true;
}

FingerPositionCost::FingerPositionCost(const double* offsets, const double* targets, double weight)
    : weight_(weight) {
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) offsets_[i][k] = offsets[3 * i + k];
  for (int i = 0; i < 2; ++i)
    for (int k = 0; k < 3; ++k) targets_[i][k] = targets[3 * i + k];
}

bool FingerPositionCost::Evaluate(double const* const* p, double* r, double** J) const {
  const double* a0 = p[0];
  const double* a1 = p[1];
  const double* theta = p[2];
  const double phi1[3] = {a0[0] * theta[0], a0[1] * theta[0], a0[2] * theta[0]};
  const double phi2[3] = {a1[0] * theta[1], a1[1] * theta[1], a1[2] * theta[1]};
  double L1[9], L2[9], L12[9];
  core::AngleAxisToRotationMatrix(phi1, L1);
  core::AngleAxisToRotationMatrix(phi2, L2);
  core::MultiplyRotations(L1, L2, L12);
  double d2[3], l2o3[3], d3[3];
  core::RotatePoint(L1, offsets_[1], d2);
  core::RotatePoint(L2, offsets_[2], l2o3);
  core::RotatePoint(L12, offsets_[2], d3);
  for (int k = 0; k < 3; ++k) {
    const double p2 = offsets_[0][k] + d2[k];
    r[k] = weight_ * (p2 - targets_[0][k]);
    r[3 + k] = weight_ * (p2 + d3[k] - targets_[1][k]);
  }
  if (J == nullptr) return true;
  // L Exp(e) u ~ L (u + e x u): d(L u)/de = -L [u]x, then de/dphi = J_r(phi).
  auto lever = [](const double* L, const double* u, const double* phi, double* out) {
    const double S[9] = {0, -u[2], u[1], u[2], 0, -u[0], -u[1], u[0], 0};
    double LS[9], Jr[9];
    core::MultiplyRotations(L, S, LS);
    RightJacobian(phi, Jr);
    core::MultiplyRotations(LS, Jr, out);
    for (int i = 0; i < 9; ++i) out[i] = -out[i];
  };
  const double u3[3] = {offsets_[1][0] + l2o3[0], offsets_[1][1] + l2o3[1],
                        offsets_[1][2] + l2o3[2]};
  double P2_1[9], P3_1[9], P3_2[9];  // dp2/dphi1, dp3/dphi1, dp3/dphi2.
  lever(L1, offsets_[1], phi1, P2_1);
  lever(L1, u3, phi1, P3_1);
  lever(L12, offsets_[2], phi2, P3_2);
  for (int b = 0; b < 3; ++b)
    if (J[b] != nullptr) std::fill(J[b], J[b] + 18, 0.0);
  for (int row = 0; row < 6; ++row) {
    const double* g1 = row < 3 ? P2_1 + 3 * row : P3_1 + 3 * (row - 3);
    const double* g2 = row < 3 ? nullptr : P3_2 + 3 * (row - 3);
    if (J[0] != nullptr)
      for (int c = 0; c < 3; ++c) J[0][3 * row + c] = weight_ * theta[0] * g1[c];
    if (J[1] != nullptr && g2 != nullptr)
      for (int c = 0; c < 3; ++c) J[1][3 * row + c] = weight_ * theta[1] * g2[c];
    if (J[2] != nullptr) {
      J[2][3 * row] = weight_ * (g1[0] * a0[0] + g1[1] * a0[1] + g1[2] * a0[2]);
      if (g2 != nullptr)
        J[2][3 * row + 1] = weight_ * (g2[0] * a1[0] + g2[1] * a1[1] + g2[2] * a1[2]);
    }
  }
  return true;
}

ceres::CostFunction* NewRotationDataCost(const double* observed, const double* center,
                                         double weight, bool autodiff) {
  if (!autodiff) return new RotationDataCost(observed, center, weight);
  auto* f = new RotationDataFunctor;
  TransposeMultiply(observed, center, f->observed_t_center);
  f->weight = weight;
  return new ceres::AutoDiffCostFunction<RotationDataFunctor, 3, 3>(f);
}

ceres::CostFunction* NewRotationVelocityCost(const double* center0, const double* center1,
                                             double weight, bool autodiff) {
  if (!autodiff) return new RotationVelocityCost(center0, center1, weight);
  auto* f = new RotationVelocityFunctor;
  TransposeMultiply(center0, center1, f->center_delta);
  f->weight = weight;
  return new ceres::AutoDiffCostFunction<RotationVelocityFunctor, 3, 3, 3>(f);
}

ceres::CostFunction* NewRotationAccelerationCost(const double* center_prev, const double* center,
                                                 const double* center_next, double weight,
                                                 bool autodiff) {
  if (!autodiff) return new RotationAccelerationCost(center_prev, center, center_next, weight);
  auto* f = new RotationAccelerationFunctor;
  TransposeMultiply(center_prev, center, f->center_delta_prev);
  TransposeMultiply(center, center_next, f->center_delta_next);
  f->weight = weight;
  return new ceres::AutoDiffCostFunction<RotationAccelerationFunctor, 3, 3, 3, 3>(f);
}

ceres::CostFunction* NewFingerRotationCost(const double* observed, double weight, bool autodiff) {
  if (!autodiff) return new FingerRotationCost(observed, weight);
  auto* f = new FingerRotationFunctor;
  for (int i = 0; i < 3; ++i) Transpose(observed + 9 * i, f->observed_t[i]);
  f->weight = weight;
  return new ceres::AutoDiffCostFunction<FingerRotationFunctor, 9, 3, 3, 3, 3>(f);
}

ceres::CostFunction* NewFingerPositionCost(const double* offsets, const double* targets,
                                           double weight, bool autodiff) {
  if (!autodiff) return new FingerPositionCost(offsets, targets, weight);
  auto* f = new FingerPositionFunctor;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) f->offsets[i][k] = offsets[3 * i + k];
  for (int i = 0; i < 2; ++i)
    for (int k = 0; k < 3; ++k) f->targets[i][k] = targets[3 * i + k];
  f->weight = weight;
  return new ceres::AutoDiffCostFunction<FingerPositionFunctor, 6, 3, 3, 3>(f);
}

}  // namespace dsag::refine
