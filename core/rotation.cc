#include "core/rotation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/SVD>

namespace dsag::core {
namespace {

using RowMajor3d = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

// The templates work on row-major arrays; Eigen's default is column-major.
RowMajor3d ToRowMajor(const Eigen::Matrix3d& R) { return RowMajor3d(R); }

void ToWxyz(const Eigen::Quaterniond& q, double* out) {
  out[0] = q.w();
  out[1] = q.x();
  out[2] = q.y();
  out[3] = q.z();
}

Eigen::Quaterniond FromWxyz(const double* q) { return Eigen::Quaterniond(q[0], q[1], q[2], q[3]); }

Eigen::Quaterniond Negated(const Eigen::Quaterniond& q) {
  return Eigen::Quaterniond(-q.w(), -q.x(), -q.y(), -q.z());
}

template <typename T>
int64_t SixdToMatricesImpl(const T* sixd, int64_t n, T* matrices) {
  int64_t degenerate = 0;
  for (int64_t i = 0; i < n; ++i) {
    // Gram-Schmidt in double whatever the storage type, so that float data
    // gets the same thresholds and an orthonormal result to float rounding.
    double d[6], R[9];
    for (int k = 0; k < 6; ++k) d[k] = static_cast<double>(sixd[6 * i + k]);
    if (!SixdToRotationMatrix(d, R)) ++degenerate;
    for (int k = 0; k < 9; ++k) matrices[9 * i + k] = static_cast<T>(R[k]);
  }
  return degenerate;
}

template <typename T>
void MatricesToSixdImpl(const T* matrices, int64_t n, T* sixd) {
  for (int64_t i = 0; i < n; ++i) RotationMatrixToSixd(matrices + 9 * i, sixd + 6 * i);
}

}  // namespace

Eigen::Matrix3d AngleAxisToRotationMatrix(const Eigen::Vector3d& aa) {
  RowMajor3d R;
  AngleAxisToRotationMatrix(aa.data(), R.data());
  return R;
}

Eigen::Vector3d RotationMatrixToAngleAxis(const Eigen::Matrix3d& R) {
  const RowMajor3d r = ToRowMajor(R);
  Eigen::Vector3d aa;
  RotationMatrixToAngleAxis(r.data(), aa.data());
  return aa;
}

Eigen::Quaterniond AngleAxisToQuaternion(const Eigen::Vector3d& aa) {
  double q[4];
  AngleAxisToQuaternion(aa.data(), q);
  return FromWxyz(q);
}

Eigen::Vector3d QuaternionToAngleAxis(const Eigen::Quaterniond& q) {
  double w[4];
  ToWxyz(q, w);
  Eigen::Vector3d aa;
  QuaternionToAngleAxis(w, aa.data());
  return aa;
}

Eigen::Matrix3d QuaternionToRotationMatrix(const Eigen::Quaterniond& q) {
  double w[4];
  ToWxyz(q, w);
  RowMajor3d R;
  QuaternionToRotationMatrix(w, R.data());
  return R;
}

Eigen::Quaterniond RotationMatrixToQuaternion(const Eigen::Matrix3d& R) {
  const RowMajor3d r = ToRowMajor(R);
  double q[4];
  RotationMatrixToQuaternion(r.data(), q);
  return FromWxyz(q);
}

Sixd RotationMatrixToSixd(const Eigen::Matrix3d& R) {
  const RowMajor3d r = ToRowMajor(R);
  Sixd d;
  RotationMatrixToSixd(r.data(), d.data());
  return d;
}

Eigen::Matrix3d SixdToRotationMatrix(const Sixd& d, bool* well_conditioned) {
  RowMajor3d R;
  const bool ok = SixdToRotationMatrix(d.data(), R.data());
  if (well_conditioned) *well_conditioned = ok;
  return R;
}

Sixd RotationMatrixToSixdPytorch3d(const Eigen::Matrix3d& R) {
  const RowMajor3d r = ToRowMajor(R);
  Sixd d;
  RotationMatrixToSixdPytorch3d(r.data(), d.data());
  return d;
}

Eigen::Matrix3d SixdPytorch3dToRotationMatrix(const Sixd& d, bool* well_conditioned) {
  RowMajor3d R;
  const bool ok = SixdPytorch3dToRotationMatrix(d.data(), R.data());
  if (well_conditioned) *well_conditioned = ok;
  return R;
}

Sixd SixdFromPytorch3d(const Sixd& pytorch3d, bool* well_conditioned) {
  return RotationMatrixToSixd(SixdPytorch3dToRotationMatrix(pytorch3d, well_conditioned));
}

Sixd SixdToPytorch3d(const Sixd& ours, bool* well_conditioned) {
  return RotationMatrixToSixdPytorch3d(SixdToRotationMatrix(ours, well_conditioned));
}

double ProjectToRotation(const Eigen::Matrix3d& M, Eigen::Matrix3d* R) {
  if (!M.allFinite()) {
    *R = Eigen::Matrix3d::Identity();
    return std::numeric_limits<double>::infinity();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  // Flipping the axis of the smallest singular value (the last one) is the
  // cheapest way to reach det = +1 when M is a reflection.
  Eigen::Vector3d s(1.0, 1.0, (U * V.transpose()).determinant() < 0 ? -1.0 : 1.0);
  *R = U * s.asDiagonal() * V.transpose();
  return (M - *R).norm();
}

double GeodesicAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::Matrix3d d = a.transpose() * b;
  const Eigen::Vector3d v(d(2, 1) - d(1, 2), d(0, 2) - d(2, 0), d(1, 0) - d(0, 1));
  // atan2 of (sin, cos) is accurate at every angle, unlike acos of the trace.
  return std::atan2(0.5 * v.norm(), 0.5 * (d.trace() - 1.0));
}

double GeodesicAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const Eigen::Quaterniond d = a.normalized().conjugate() * b.normalized();
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

Eigen::Quaterniond Slerp(const Eigen::Quaterniond& a_in, const Eigen::Quaterniond& b_in, double t) {
  const Eigen::Vector4d a = a_in.normalized().coeffs();
  Eigen::Vector4d b = b_in.normalized().coeffs();
  if (a.dot(b) < 0) b = -b;
  // The angle between the 4-vectors from chord lengths: accurate for both
  // tiny and large angles, where acos(a . b) is not.
  const double omega = 2.0 * std::atan2((b - a).norm(), (b + a).norm());
  Eigen::Vector4d r;
  if (omega < 1e-8) {
    r = (1.0 - t) * a + t * b;
  } else {
    const double s = std::sin(omega);
    r = (std::sin((1.0 - t) * omega) / s) * a + (std::sin(t * omega) / s) * b;
  }
  r.normalize();
  return Eigen::Quaterniond(r[3], r[0], r[1], r[2]);
}

Eigen::Vector3d QuaternionLog(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q = Negated(q);
  const double s = q.vec().norm();
  if (s < 1e-12) return q.vec() / q.w();
  return q.vec() * (std::atan2(s, q.w()) / s);
}

Eigen::Quaterniond QuaternionExp(const Eigen::Vector3d& v) {
  const double phi2 = v.squaredNorm();
  double k, w;
  if (phi2 > kSmallAngleSquared) {
    const double phi = std::sqrt(phi2);
    k = std::sin(phi) / phi;
    w = std::cos(phi);
  } else {
    k = 1.0 - phi2 / 6.0;
    w = 1.0 - phi2 / 2.0;
  }
  return Eigen::Quaterniond(w, k * v[0], k * v[1], k * v[2]).normalized();
}

Eigen::Quaterniond SquadControlPoint(const Eigen::Quaterniond& prev_in,
                                     const Eigen::Quaterniond& q_in,
                                     const Eigen::Quaterniond& next_in) {
  const Eigen::Quaterniond q = q_in.normalized();
  Eigen::Quaterniond prev = prev_in.normalized();
  Eigen::Quaterniond next = next_in.normalized();
  if (q.dot(prev) < 0) prev = Negated(prev);
  if (q.dot(next) < 0) next = Negated(next);
  const Eigen::Quaterniond inv = q.conjugate();
  const Eigen::Vector3d sum = QuaternionLog(inv * next) + QuaternionLog(inv * prev);
  return (q * QuaternionExp(-0.25 * sum)).normalized();
}

Eigen::Quaterniond Squad(const Eigen::Quaterniond& q0, const Eigen::Quaterniond& q1,
                         const Eigen::Quaterniond& s0, const Eigen::Quaterniond& s1, double t) {
  return Slerp(Slerp(q0, q1, t), Slerp(s0, s1, t), 2.0 * t * (1.0 - t));
}

int64_t SixdToRotationMatrices(const float* sixd, int64_t n, float* matrices) {
  return SixdToMatricesImpl(sixd, n, matrices);
}

int64_t SixdToRotationMatrices(const double* sixd, int64_t n, double* matrices) {
  return SixdToMatricesImpl(sixd, n, matrices);
}

void RotationMatricesToSixd(const float* matrices, int64_t n, float* sixd) {
  MatricesToSixdImpl(matrices, n, sixd);
}

void RotationMatricesToSixd(const double* matrices, int64_t n, double* sixd) {
  MatricesToSixdImpl(matrices, n, sixd);
}

}  // namespace dsag::core
