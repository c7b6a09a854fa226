// Rotations: axis-angle, 3x3 matrices, unit quaternions and the 6D
// representation, plus projection onto SO(3), geodesic distance, slerp and
// squad.
//
// Conventions (DESIGN.md "Rotations"):
// - Column vectors: x_parent = R_local * x_child_offset.
// - Raw matrices are 9 values, row-major: R(i, j) = R[3 * i + j].
// - Raw quaternions are 4 values [w, x, y, z] (scalar first, like Ceres).
// - Axis-angle is a 3-vector: unit axis times angle in radians.
// - 6D, our layout (MUGL/DSAG): the first two columns of R interleaved as
//   [R00, R01, R10, R11, R20, R21]. The pytorch3d layout stores the first
//   two rows instead, [R00, R01, R02, R10, R11, R12]; the two are different
//   numbers for the same rotation, so conversions are explicit and never
//   guessed.
//
// The templates on raw pointers take any scalar with the arithmetic of a
// double and sqrt/sin/cos/atan2 found by argument-dependent lookup, so they
// work with ceres::Jet for automatic differentiation; branches compare only
// values, and the small-angle paths use Taylor series in the squared angle so
// that derivatives stay finite at zero. No header here depends on Ceres.
#pragma once

#include <cmath>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace dsag::core {

using Sixd = Eigen::Matrix<double, 6, 1>;

// Below this squared angle the Taylor branches are used; they keep the
// second-order term, so their truncation error (of order angle^4, relative)
// is far below double precision there.
constexpr double kSmallAngleSquared = 1e-10;

// ---------------------------------------------------------------------------
// Templates on raw arrays (usable with ceres::Jet).
// ---------------------------------------------------------------------------

// Rodrigues' formula: R = I + sin(t)/t [w]x + (1 - cos(t))/t^2 [w]x^2.
template <typename T>
void AngleAxisToRotationMatrix(const T* aa, T* R) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta2 = aa[0] * aa[0] + aa[1] * aa[1] + aa[2] * aa[2];
  T a, b;  // a = sin(t)/t, b = (1 - cos(t))/t^2.
  if (theta2 > T(kSmallAngleSquared)) {
    const T theta = sqrt(theta2);
    a = sin(theta) / theta;
    b = (T(1) - cos(theta)) / theta2;
  } else {
    a = T(1) - theta2 / T(6);
    b = T(0.5) - theta2 / T(24);
  }
  const T& x = aa[0];
  const T& y = aa[1];
  const T& z = aa[2];
  R[0] = T(1) - b * (y * y + z * z);
  R[1] = b * x * y - a * z;
  R[2] = b * x * z + a * y;
  R[3] = b * x * y + a * z;
  R[4] = T(1) - b * (x * x + z * z);
  R[5] = b * y * z - a * x;
  R[6] = b * x * z - a * y;
  R[7] = b * y * z + a * x;
  R[8] = T(1) - b * (x * x + y * y);
}

// Inverse of Rodrigues' formula; the result has angle in [0, pi].
//
// Up to about 134 degrees the axis comes from the antisymmetric part
// v = sin(t) * axis, which is well conditioned there. Beyond, sin(t) -> 0
// and the axis is recovered from the symmetric part
// (R + R^T)/2 - cos(t) I = (1 - cos(t)) axis axis^T, using the column of the
// largest diagonal entry; the sign is chosen so that axis . v >= 0 and the
// angle is atan2(axis . v, cos(t)), accurate to the last bit near pi. At
// exactly pi, (axis, pi) and (-axis, pi) are the same rotation and v = 0
// carries no sign: the result then has a positive component along the axis
// of the largest diagonal entry of R (ties broken by the lower index).
template <typename T>
void RotationMatrixToAngleAxis(const T* R, T* aa) {
  using std::atan2;
  using std::sqrt;
  const T v[3] = {T(0.5) * (R[7] - R[5]), T(0.5) * (R[2] - R[6]), T(0.5) * (R[3] - R[1])};
  T c = T(0.5) * (R[0] + R[4] + R[8] - T(1));
  if (c > T(-0.7)) {
    const T s2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    T factor;  // theta / sin(theta).
    if (s2 > T(kSmallAngleSquared)) {
      const T s = sqrt(s2);
      factor = atan2(s, c) / s;
    } else {
      factor = T(1) + s2 / T(6);
    }
    for (int i = 0; i < 3; ++i) aa[i] = v[i] * factor;
    return;
  }
  if (c < T(-1)) c = T(-1);
  // B = (1 - c) a a^T, from the symmetric part.
  const T B[9] = {R[0] - c, T(0.5) * (R[1] + R[3]), T(0.5) * (R[2] + R[6]), T(0.5) * (R[1] + R[3]),
                  R[4] - c, T(0.5) * (R[5] + R[7]), T(0.5) * (R[2] + R[6]), T(0.5) * (R[5] + R[7]),
                  R[8] - c};
  int k = 0;
  if (B[4] > B[0]) k = 1;
  if (B[8] > B[4 * k]) k = 2;
  // Column k of B is (1 - c) a_k a; its norm is (1 - c) |a_k|.
  T axis[3] = {B[k], B[3 + k], B[6 + k]};
  const T n = sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
  for (int i = 0; i < 3; ++i) axis[i] = axis[i] / n;
  T s = axis[0] * v[0] + axis[1] * v[1] + axis[2] * v[2];
  if (s < T(0)) {
    for (int i = 0; i < 3; ++i) axis[i] = -axis[i];
    s = -s;
  }
  const T theta = atan2(s, c);
  for (int i = 0; i < 3; ++i) aa[i] = axis[i] * theta;
}

// q = [cos(t/2), sin(t/2) * axis].
template <typename T>
void AngleAxisToQuaternion(const T* aa, T* q) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta2 = aa[0] * aa[0] + aa[1] * aa[1] + aa[2] * aa[2];
  T k;
  if (theta2 > T(kSmallAngleSquared)) {
    const T theta = sqrt(theta2);
    const T half = T(0.5) * theta;
    k = sin(half) / theta;
    q[0] = cos(half);
  } else {
    k = T(0.5) - theta2 / T(48);
    q[0] = T(1) - theta2 / T(8);
  }
  q[1] = aa[0] * k;
  q[2] = aa[1] * k;
  q[3] = aa[2] * k;
}

// For a unit quaternion; q and -q give the same result, with angle in
// [0, pi].
template <typename T>
void QuaternionToAngleAxis(const T* q, T* aa) {
  using std::atan2;
  using std::sqrt;
  const T s2 = q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  T k;
  if (s2 > T(kSmallAngleSquared)) {
    const T s = sqrt(s2);
    // With w < 0 the angle 2 atan2(s, w) would exceed pi; -q is the same
    // rotation with the shorter angle.
    const T theta = q[0] < T(0) ? T(2) * atan2(-s, -q[0]) : T(2) * atan2(s, q[0]);
    k = theta / s;
  } else {
    // theta / s = 2 atan(s / w) / s = (2 / w) (1 - s^2 / (3 w^2) + ...), for
    // either sign of w (the sign folds -q onto q).
    k = T(2) / q[0] * (T(1) - s2 / (T(3) * q[0] * q[0]));
  }
  aa[0] = q[1] * k;
  aa[1] = q[2] * k;
  aa[2] = q[3] * k;
}

// Any non-zero quaternion; it is normalised on the way (divided by |q|^2).
template <typename T>
void QuaternionToRotationMatrix(const T* q, T* R) {
  const T& w = q[0];
  const T& x = q[1];
  const T& y = q[2];
  const T& z = q[3];
  const T n2 = w * w + x * x + y * y + z * z;
  const T s = T(2) / n2;
  R[0] = T(1) - s * (y * y + z * z);
  R[1] = s * (x * y - w * z);
  R[2] = s * (x * z + w * y);
  R[3] = s * (x * y + w * z);
  R[4] = T(1) - s * (x * x + z * z);
  R[5] = s * (y * z - w * x);
  R[6] = s * (x * z - w * y);
  R[7] = s * (y * z + w * x);
  R[8] = T(1) - s * (x * x + y * y);
}

// Shepperd's method: the largest of w, x, y, z is taken from the diagonal, so
// no division by a small number happens anywhere, including at 180 degrees.
// The result has w >= 0.
template <typename T>
void RotationMatrixToQuaternion(const T* R, T* q) {
  using std::sqrt;
  const T trace = R[0] + R[4] + R[8];
  if (trace >= R[0] && trace >= R[4] && trace >= R[8]) {
    const T r = sqrt(T(1) + trace);
    const T s = T(0.5) / r;
    q[0] = T(0.5) * r;
    q[1] = (R[7] - R[5]) * s;
    q[2] = (R[2] - R[6]) * s;
    q[3] = (R[3] - R[1]) * s;
  } else {
    int i = 0;
    if (R[4] > R[0]) i = 1;
    if (R[8] > R[4 * i]) i = 2;
    const int j = (i + 1) % 3;
    const int k = (j + 1) % 3;
    const T r = sqrt(T(1) + R[4 * i] - R[4 * j] - R[4 * k]);
    const T s = T(0.5) / r;
    q[0] = (R[3 * k + j] - R[3 * j + k]) * s;
    q[1 + i] = T(0.5) * r;
    q[1 + j] = (R[3 * j + i] + R[3 * i + j]) * s;
    q[1 + k] = (R[3 * k + i] + R[3 * i + k]) * s;
    if (q[0] < T(0))
      for (int m = 0; m < 4; ++m) q[m] = -q[m];
  }
}

namespace internal {

// Squared norms below this, or not finite, count as a zero column.
constexpr double kSixdZeroSquared = 1e-12;
// The second column counts as parallel to the first when the part of it
// orthogonal to the first is shorter than 1e-6 of its length.
constexpr double kSixdParallelSquared = 1e-12;
constexpr double kSixdHugeSquared = 1e300;

// Gram-Schmidt on two 3-vectors a1, a2 into orthonormal b1, b2, b3 = b1 x b2.
// Returns false when a fallback was used: a1 zero or not finite -> b1 = +x;
// a2 zero, parallel to b1 or not finite -> b2 = the coordinate axis least
// aligned with b1 (lowest index on ties), made orthogonal to b1. The output
// is always a finite rotation.
template <typename T>
bool GramSchmidt(const T* a1, const T* a2, T* b1, T* b2, T* b3) {
  using std::sqrt;
  bool ok = true;
  const T n1 = a1[0] * a1[0] + a1[1] * a1[1] + a1[2] * a1[2];
  if (n1 > T(kSixdZeroSquared) && n1 < T(kSixdHugeSquared)) {
    const T inv = T(1) / sqrt(n1);
    for (int i = 0; i < 3; ++i) b1[i] = a1[i] * inv;
  } else {
    ok = false;
    b1[0] = T(1);
    b1[1] = T(0);
    b1[2] = T(0);
  }
  T d = b1[0] * a2[0] + b1[1] * a2[1] + b1[2] * a2[2];
  T u[3];
  for (int i = 0; i < 3; ++i) u[i] = a2[i] - d * b1[i];
  const T n2 = a2[0] * a2[0] + a2[1] * a2[1] + a2[2] * a2[2];
  const T nu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
  if (!(n2 > T(kSixdZeroSquared) && n2 < T(kSixdHugeSquared) &&
        nu > T(kSixdParallelSquared) * n2)) {
    ok = false;
    int k = 0;
    T best = b1[0] * b1[0];
    for (int i = 1; i < 3; ++i) {
      if (b1[i] * b1[i] < best) {
        best = b1[i] * b1[i];
        k = i;
      }
    }
    for (int i = 0; i < 3; ++i) u[i] = -b1[k] * b1[i];
    u[k] = u[k] + T(1);
  }
  const T inv = T(1) / sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
  for (int i = 0; i < 3; ++i) b2[i] = u[i] * inv;
  b3[0] = b1[1] * b2[2] - b1[2] * b2[1];
  b3[1] = b1[2] * b2[0] - b1[0] * b2[2];
  b3[2] = b1[0] * b2[1] - b1[1] * b2[0];
  return ok;
}

}  // namespace internal

// 6D (our layout) -> rotation matrix by Gram-Schmidt on the two columns:
// R = [b1 b2 b1 x b2]. Returns true when the input was well conditioned and
// false when a fallback was used (a zero or non-finite first column becomes
// +x; a zero, non-finite or parallel second column becomes the coordinate
// axis least aligned with the first, orthogonalised). Never produces NaN.
template <typename T>
bool SixdToRotationMatrix(const T* d, T* R) {
  const T a1[3] = {d[0], d[2], d[4]};
  const T a2[3] = {d[1], d[3], d[5]};
  T b1[3], b2[3], b3[3];
  const bool ok = internal::GramSchmidt(a1, a2, b1, b2, b3);
  for (int i = 0; i < 3; ++i) {
    R[3 * i + 0] = b1[i];
    R[3 * i + 1] = b2[i];
    R[3 * i + 2] = b3[i];
  }
  return ok;
}

// Rotation matrix -> 6D (our layout): the first two columns, interleaved.
template <typename T>
void RotationMatrixToSixd(const T* R, T* d) {
  d[0] = R[0];
  d[1] = R[1];
  d[2] = R[3];
  d[3] = R[4];
  d[4] = R[6];
  d[5] = R[7];
}

// 6D in the pytorch3d layout (first two rows) -> matrix, Gram-Schmidt on the
// rows as pytorch3d's rotation_6d_to_matrix does: R = [b1; b2; b1 x b2].
// Same return value and fallbacks as SixdToRotationMatrix.
template <typename T>
bool SixdPytorch3dToRotationMatrix(const T* d, T* R) {
  T b1[3], b2[3], b3[3];
  const bool ok = internal::GramSchmidt(d, d + 3, b1, b2, b3);
  for (int i = 0; i < 3; ++i) {
    R[i] = b1[i];
    R[3 + i] = b2[i];
    R[6 + i] = b3[i];
  }
  return ok;
}

// Rotation matrix -> 6D in the pytorch3d layout: the first two rows.
template <typename T>
void RotationMatrixToSixdPytorch3d(const T* R, T* d) {
  for (int i = 0; i < 6; ++i) d[i] = R[i];
}

// Matrix product C = A * B of row-major 3x3 matrices; C must not alias A or B.
template <typename T>
void MultiplyRotations(const T* A, const T* B, T* C) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
}

// y = R * x for a row-major 3x3 R; y must not alias x.
template <typename T>
void RotatePoint(const T* R, const T* x, T* y) {
  for (int i = 0; i < 3; ++i) y[i] = R[3 * i] * x[0] + R[3 * i + 1] * x[1] + R[3 * i + 2] * x[2];
}

// ---------------------------------------------------------------------------
// Double-precision API on Eigen types.
// ---------------------------------------------------------------------------

Eigen::Matrix3d AngleAxisToRotationMatrix(const Eigen::Vector3d& aa);
Eigen::Vector3d RotationMatrixToAngleAxis(const Eigen::Matrix3d& R);
Eigen::Quaterniond AngleAxisToQuaternion(const Eigen::Vector3d& aa);
Eigen::Vector3d QuaternionToAngleAxis(const Eigen::Quaterniond& q);
Eigen::Matrix3d QuaternionToRotationMatrix(const Eigen::Quaterniond& q);
// The result has w >= 0.
Eigen::Quaterniond RotationMatrixToQuaternion(const Eigen::Matrix3d& R);

// 6D, our layout. `well_conditioned`, when given, receives false where a
// fallback was used (see the template above).
Sixd RotationMatrixToSixd(const Eigen::Matrix3d& R);
Eigen::Matrix3d SixdToRotationMatrix(const Sixd& d, bool* well_conditioned = nullptr);
// 6D, pytorch3d layout.
Sixd RotationMatrixToSixdPytorch3d(const Eigen::Matrix3d& R);
Eigen::Matrix3d SixdPytorch3dToRotationMatrix(const Sixd& d, bool* well_conditioned = nullptr);
// Layout conversions go through the matrix, since each layout keeps different
// entries of R: exact for a valid rotation, a Gram-Schmidt projection
// otherwise.
Sixd SixdFromPytorch3d(const Sixd& pytorch3d, bool* well_conditioned = nullptr);
Sixd SixdToPytorch3d(const Sixd& ours, bool* well_conditioned = nullptr);

// The rotation nearest to M in the Frobenius norm (SVD: U diag(1, 1, det) V^T,
// so det = +1 even when det M < 0). Returns |M - R|_F. A non-finite M gives
// the identity and +infinity.
double ProjectToRotation(const Eigen::Matrix3d& M, Eigen::Matrix3d* R);

// Angle in [0, pi] of the rotation taking a to b (geodesic distance on SO(3)).
double GeodesicAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);
// Same for unit quaternions; q and -q are the same rotation.
double GeodesicAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// Spherical linear interpolation along the shortest arc (b is negated when
// a . b < 0), t in [0, 1] (values outside extrapolate). Inputs are
// normalised; the result is unit.
Eigen::Quaterniond Slerp(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double t);

// Quaternion logarithm of a unit quaternion: the pure quaternion
// (0, axis * angle / 2), as a 3-vector. q and -q give the same result (the
// log of the one with w >= 0, so |result| <= pi / 2); Exp is its inverse.
Eigen::Vector3d QuaternionLog(const Eigen::Quaterniond& q);
Eigen::Quaterniond QuaternionExp(const Eigen::Vector3d& v);

// Squad's inner control point for q between prev and next (Shoemake):
// s = q exp(-(log(q^-1 next) + log(q^-1 prev)) / 4), with prev and next
// first brought to q's hemisphere. At a sequence end pass prev = q or
// next = q.
Eigen::Quaterniond SquadControlPoint(const Eigen::Quaterniond& prev, const Eigen::Quaterniond& q,
                                     const Eigen::Quaterniond& next);
// Spherical quadrangle interpolation between q0 and q1 with control points s0,
// s1: slerp(slerp(q0, q1, t), slerp(s0, s1, t), 2t(1 - t)). C1 across
// segments when the control points come from SquadControlPoint.
Eigen::Quaterniond Squad(const Eigen::Quaterniond& q0, const Eigen::Quaterniond& q1,
                         const Eigen::Quaterniond& s0, const Eigen::Quaterniond& s1, double t);

// Converts n 6D rotations (our layout) to n row-major 3x3 matrices. Returns
// the number that were degenerate (fallback used).
int64_t SixdToRotationMatrices(const float* sixd, int64_t n, float* matrices);
int64_t SixdToRotationMatrices(const double* sixd, int64_t n, double* matrices);
// n row-major 3x3 matrices -> n 6D (our layout).
void RotationMatricesToSixd(const float* matrices, int64_t n, float* sixd);
void RotationMatricesToSixd(const double* matrices, int64_t n, double* sixd);

}  // namespace dsag::core
