#include "core/rotation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace dsag::core {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d RandomAxis(std::mt19937* rng) {
  std::normal_distribution<double> normal;
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(normal(*rng), normal(*rng), normal(*rng));
  } while (v.norm() < 1e-3);
  return v.normalized();
}

// Eigen's own angle-axis is an independent reference for Rodrigues.
Eigen::Matrix3d Reference(const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

double OrthonormalityError(const Eigen::Matrix3d& R) {
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() + std::abs(R.determinant() - 1);
}

TEST(RotationTest, ColumnVectorConventionRotatesXToYAboutZ) {
  const Eigen::Matrix3d R = AngleAxisToRotationMatrix(Eigen::Vector3d(0, 0, kPi / 2));
  const Eigen::Vector3d y = R * Eigen::Vector3d(1, 0, 0);
  EXPECT_NEAR((y - Eigen::Vector3d(0, 1, 0)).norm(), 0, 1e-15);
  // Raw templates are row-major: R[3 * i + j] = R(i, j).
  const double aa[3] = {0, 0, kPi / 2};
  double r[9];
  AngleAxisToRotationMatrix(aa, r);
  EXPECT_NEAR(r[3], 1.0, 1e-15);   // R(1, 0)
  EXPECT_NEAR(r[1], -1.0, 1e-15);  // R(0, 1)
}

TEST(RotationTest, RodriguesMatchesEigenOnRandomRotations) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> angle(0, kPi);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d axis = RandomAxis(&rng);
    const double theta = angle(rng);
    const Eigen::Matrix3d R = AngleAxisToRotationMatrix(Eigen::Vector3d(axis * theta));
    EXPECT_LT((R - Reference(axis, theta)).norm(), 1e-14);
    EXPECT_LT(OrthonormalityError(R), 1e-14);
    const Eigen::Vector3d back = RotationMatrixToAngleAxis(R);
    EXPECT_LT((back - axis * theta).norm(), 1e-13) << "angle " << theta;
  }
}

TEST(RotationTest, AngleAxisRoundTripsNearZero) {
  std::mt19937 rng(2);
  for (double theta : {0.0, 1e-14, 1e-10, 1e-8, 1e-6, 1e-5, 1e-3}) {
    for (int i = 0; i < 50; ++i) {
      const Eigen::Vector3d aa = RandomAxis(&rng) * theta;
      const Eigen::Matrix3d R = AngleAxisToRotationMatrix(aa);
      if (theta > 0) {
        EXPECT_LT((R - Reference(aa.normalized(), theta)).norm(), 1e-15);
      }
      const Eigen::Vector3d back = RotationMatrixToAngleAxis(R);
      // Relative accuracy holds even at 1e-8: the antisymmetric part is
      // computed without cancellation.
      EXPECT_LE((back - aa).norm(), 1e-12 * theta + 1e-300) << theta;
      const Eigen::Vector3d via_q = QuaternionToAngleAxis(AngleAxisToQuaternion(aa));
      EXPECT_LE((via_q - aa).norm(), 1e-14 * theta + 1e-300) << theta;
    }
  }
}

TEST(RotationTest, AngleAxisRoundTripsJustBelowPi) {
  std::mt19937 rng(3);
  for (double eps : {1e-9, 1e-7, 1e-4, 1e-2}) {
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d axis = RandomAxis(&rng);
      const Eigen::Vector3d aa = axis * (kPi - eps);
      const Eigen::Matrix3d R = AngleAxisToRotationMatrix(aa);
      const Eigen::Vector3d back = RotationMatrixToAngleAxis(R);
      // Same sign: sin(angle) > 0 still decides it.
      EXPECT_LT((back - aa).norm(), 1e-12) << "pi - " << eps;
      const Eigen::Quaterniond q = RotationMatrixToQuaternion(R);
      EXPECT_LT((QuaternionToAngleAxis(q) - aa).norm(), 1e-12);
    }
  }
}

TEST(RotationTest, AngleAxisAtExactlyPiRecoversAxisUpToSign) {
  std::mt19937 rng(4);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d axis = RandomAxis(&rng);
    // R = 2 a a^T - I is exactly a half turn, with no antisymmetric part.
    const Eigen::Matrix3d R = 2 * axis * axis.transpose() - Eigen::Matrix3d::Identity();
    const Eigen::Vector3d back = RotationMatrixToAngleAxis(R);
    EXPECT_NEAR(back.norm(), kPi, 1e-14);
    const double sign = back.dot(axis) > 0 ? 1.0 : -1.0;
    EXPECT_LT((back - sign * kPi * axis).norm(), 1e-13);
    // Documented sign: positive along the axis of the largest diagonal entry.
    int k;
    R.diagonal().maxCoeff(&k);
    EXPECT_GT(back[k], 0);
    EXPECT_LT((AngleAxisToRotationMatrix(back) - R).norm(), 1e-13);
  }
  // Half turn about x.
  const Eigen::Vector3d x = RotationMatrixToAngleAxis(Eigen::Vector3d(1, -1, -1).asDiagonal());
  EXPECT_NEAR((x - Eigen::Vector3d(kPi, 0, 0)).norm(), 0, 1e-15);
}

TEST(RotationTest, QuaternionMatrixRoundTrips) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> angle(0, kPi);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d aa = RandomAxis(&rng) * angle(rng);
    const Eigen::Quaterniond q = AngleAxisToQuaternion(aa);
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    const Eigen::Matrix3d R = QuaternionToRotationMatrix(q);
    EXPECT_LT((R - AngleAxisToRotationMatrix(aa)).norm(), 1e-14);
    // Eigen's quaternion uses the same Hamilton convention.
    EXPECT_LT((R - q.toRotationMatrix()).norm(), 1e-14);
    const Eigen::Quaterniond back = RotationMatrixToQuaternion(R);
    EXPECT_GE(back.w(), 0);
    const double sign = back.dot(q) < 0 ? -1.0 : 1.0;
    EXPECT_LT((back.coeffs() - sign * q.coeffs()).norm(), 1e-14);
    EXPECT_LT((QuaternionToAngleAxis(q) - aa).norm(), 1e-13);
    // -q is the same rotation, and converts to the same axis-angle.
    const Eigen::Quaterniond neg(-q.w(), -q.x(), -q.y(), -q.z());
    EXPECT_LT((QuaternionToAngleAxis(neg) - aa).norm(), 1e-13);
  }
  // Non-unit quaternions are normalised by the matrix conversion.
  const Eigen::Quaterniond scaled(2, 0, 0, 2);
  EXPECT_LT((QuaternionToRotationMatrix(scaled) -
             AngleAxisToRotationMatrix(Eigen::Vector3d(0, 0, kPi / 2)))
                .norm(),
            1e-15);
}

TEST(RotationTest, SixdOurLayoutIsFirstTwoColumnsInterleaved) {
  Eigen::Matrix3d R;
  R = Reference(Eigen::Vector3d(1, 2, 3).normalized(), 0.7);
  const Sixd d = RotationMatrixToSixd(R);
  EXPECT_EQ(d[0], R(0, 0));
  EXPECT_EQ(d[1], R(0, 1));
  EXPECT_EQ(d[2], R(1, 0));
  EXPECT_EQ(d[3], R(1, 1));
  EXPECT_EQ(d[4], R(2, 0));
  EXPECT_EQ(d[5], R(2, 1));
  bool ok = false;
  EXPECT_LT((SixdToRotationMatrix(d, &ok) - R).norm(), 1e-15);
  EXPECT_TRUE(ok);
}

TEST(RotationTest, SixdPytorch3dLayoutIsFirstTwoRows) {
  const Eigen::Matrix3d R = Reference(Eigen::Vector3d(-1, 0.5, 2).normalized(), 2.1);
  const Sixd p = RotationMatrixToSixdPytorch3d(R);
  EXPECT_EQ(p[0], R(0, 0));
  EXPECT_EQ(p[1], R(0, 1));
  EXPECT_EQ(p[2], R(0, 2));
  EXPECT_EQ(p[3], R(1, 0));
  EXPECT_EQ(p[4], R(1, 1));
  EXPECT_EQ(p[5], R(1, 2));
  EXPECT_LT((SixdPytorch3dToRotationMatrix(p) - R).norm(), 1e-15);
  // The two layouts hold different numbers; the conversions go through R.
  const Sixd ours = RotationMatrixToSixd(R);
  EXPECT_GT((ours - p).norm(), 0.1);
  EXPECT_LT((SixdFromPytorch3d(p) - ours).norm(), 1e-15);
  EXPECT_LT((SixdToPytorch3d(ours) - p).norm(), 1e-15);
}

TEST(RotationTest, SixdGramSchmidtOrthonormalisesNoisyInput) {
  // Our layout: columns a1 = (d0, d2, d4) = (2, 0, 0) and a2 = (d1, d3, d5)
  // = (1, 3, 0) give b1 = x, b2 = y.
  Sixd d;
  d << 2, 1, 0, 3, 0, 0;
  EXPECT_LT((SixdToRotationMatrix(d) - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  // pytorch3d layout: rows (2, 1, 0) and (3, 0, 0).
  bool ok = false;
  const Eigen::Matrix3d P = SixdPytorch3dToRotationMatrix(d, &ok);
  EXPECT_TRUE(ok);
  EXPECT_LT((P.row(0) - Eigen::RowVector3d(2, 1, 0).normalized()).norm(), 1e-15);
  EXPECT_LT(OrthonormalityError(P), 1e-15);
  // Random noise of 10% still gives a rotation close to the clean one.
  std::mt19937 rng(6);
  std::normal_distribution<double> noise(0, 0.1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Matrix3d R = Reference(RandomAxis(&rng), 1.0);
    Sixd n = RotationMatrixToSixd(R);
    for (int k = 0; k < 6; ++k) n[k] += noise(rng);
    const Eigen::Matrix3d G = SixdToRotationMatrix(n, &ok);
    EXPECT_TRUE(ok);
    EXPECT_LT(OrthonormalityError(G), 1e-14);
    EXPECT_LT(GeodesicAngle(G, R), 0.6);
  }
}

TEST(RotationTest, DegenerateSixdFallsBackAndSaysSo) {
  bool ok = true;
  // Zero first column -> +x; second column kept when not parallel to x.
  Sixd zero_first;
  zero_first << 0, 0, 0, 1, 0, 0;
  Eigen::Matrix3d R = SixdToRotationMatrix(zero_first, &ok);
  EXPECT_FALSE(ok);
  EXPECT_TRUE(R.allFinite());
  EXPECT_LT(OrthonormalityError(R), 1e-15);
  EXPECT_LT((R - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  // Parallel columns: the first is kept, the second is a perpendicular
  // coordinate axis (the least aligned: z for a1 = (1, 0.1, 0)).
  Sixd parallel;
  parallel << 1, 2, 0.1, 0.2, 0, 0;
  ok = true;
  R = SixdToRotationMatrix(parallel, &ok);
  EXPECT_FALSE(ok);
  EXPECT_LT(OrthonormalityError(R), 1e-15);
  EXPECT_LT((R.col(0) - Eigen::Vector3d(1, 0.1, 0).normalized()).norm(), 1e-15);
  EXPECT_LT((R.col(1) - Eigen::Vector3d(0, 0, 1)).norm(), 1e-15);
  // All zeros, and NaN / infinity, give a finite rotation.
  for (double bad : {0.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    Sixd d = Sixd::Constant(bad);
    ok = true;
    R = SixdToRotationMatrix(d, &ok);
    EXPECT_FALSE(ok) << bad;
    EXPECT_TRUE(R.allFinite()) << bad;
    EXPECT_LT(OrthonormalityError(R), 1e-15) << bad;
    ok = true;
    R = SixdPytorch3dToRotationMatrix(d, &ok);
    EXPECT_FALSE(ok);
    EXPECT_LT(OrthonormalityError(R), 1e-15) << bad;
  }
  // Nearly parallel (1e-3 rad apart) is still well conditioned.
  Sixd close;
  close << 1, 1, 0, 1e-3, 0, 0;
  ok = false;
  R = SixdToRotationMatrix(close, &ok);
  EXPECT_TRUE(ok);
  EXPECT_LT((R - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  // The batch helper counts them.
  const std::vector<float> batch = {1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0};
  std::vector<float> mats(27);
  EXPECT_EQ(SixdToRotationMatrices(batch.data(), 3, mats.data()), 2);
  for (float v : mats) EXPECT_TRUE(std::isfinite(v));
}

TEST(RotationTest, ProjectionReportsFrobeniusError) {
  const Eigen::Matrix3d R = Reference(Eigen::Vector3d(0.3, -0.2, 0.9).normalized(), 1.3);
  Eigen::Matrix3d P;
  EXPECT_NEAR(ProjectToRotation(R, &P), 0.0, 1e-15);
  EXPECT_LT((P - R).norm(), 1e-15);
  // Anisotropic scaling of the columns: the nearest rotation is R itself.
  const Eigen::Matrix3d M = R * Eigen::Vector3d(1.1, 0.9, 1.0).asDiagonal();
  EXPECT_NEAR(ProjectToRotation(M, &P), std::sqrt(0.02), 1e-14);
  EXPECT_LT((P - R).norm(), 1e-14);
  // A reflection: det is forced to +1 by flipping the smallest direction.
  const Eigen::Matrix3d F = Eigen::Vector3d(1, 1, -0.5).asDiagonal();
  EXPECT_NEAR(ProjectToRotation(F, &P), 1.5, 1e-14);
  EXPECT_NEAR(P.determinant(), 1.0, 1e-15);
  EXPECT_LT((P - Eigen::Matrix3d::Identity()).norm(), 1e-14);
  // Noise: the returned error is |M - P|_F and P is orthonormal.
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.05);
  for (int i = 0; i < 100; ++i) {
    Eigen::Matrix3d N = R;
    for (int k = 0; k < 9; ++k) N(k / 3, k % 3) += noise(rng);
    const double err = ProjectToRotation(N, &P);
    EXPECT_NEAR(err, (N - P).norm(), 1e-14);
    EXPECT_LT(OrthonormalityError(P), 1e-14);
    // Nearest: no closer than R itself... and never farther than R.
    EXPECT_LE(err, (N - R).norm() + 1e-15);
  }
  const Eigen::Matrix3d bad = Eigen::Matrix3d::Constant(std::nan(""));
  EXPECT_TRUE(std::isinf(ProjectToRotation(bad, &P)));
  EXPECT_EQ(P, Eigen::Matrix3d::Identity());
}

TEST(RotationTest, GeodesicAngleIsAccurateAtEveryScale) {
  std::mt19937 rng(8);
  for (double theta : {0.0, 1e-9, 1e-4, 0.3, 2.0, kPi - 1e-9, kPi}) {
    const Eigen::Matrix3d A = Reference(RandomAxis(&rng), 0.8);
    const Eigen::Matrix3d D = Reference(RandomAxis(&rng), theta);
    EXPECT_NEAR(GeodesicAngle(A, A * D), theta, 1e-14) << theta;
    const Eigen::Quaterniond qa = RotationMatrixToQuaternion(A);
    const Eigen::Quaterniond qb = RotationMatrixToQuaternion(A * D);
    EXPECT_NEAR(GeodesicAngle(qa, qb), theta, 1e-14) << theta;
    const Eigen::Quaterniond neg(-qb.w(), -qb.x(), -qb.y(), -qb.z());
    EXPECT_NEAR(GeodesicAngle(qa, neg), theta, 1e-14) << theta;
  }
  EXPECT_NEAR(GeodesicAngle(Eigen::Matrix3d::Identity(),
                            AngleAxisToRotationMatrix(Eigen::Vector3d(1e-9, 0, 0))),
              1e-9, 1e-22);
}

TEST(RotationTest, SlerpFollowsTheShortestGeodesic) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> angle(0.01, 3.1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Quaterniond a = AngleAxisToQuaternion(RandomAxis(&rng) * angle(rng));
    const Eigen::Quaterniond b = AngleAxisToQuaternion(RandomAxis(&rng) * angle(rng));
    const double total = GeodesicAngle(a, b);
    const Eigen::Quaterniond neg_b(-b.w(), -b.x(), -b.y(), -b.z());
    for (double t : {0.0, 0.25, 0.5, 0.9, 1.0}) {
      const Eigen::Quaterniond q = Slerp(a, b, t);
      EXPECT_NEAR(q.norm(), 1.0, 1e-15);
      EXPECT_NEAR(GeodesicAngle(a, q), t * total, 1e-12);
      EXPECT_NEAR(GeodesicAngle(q, b), (1 - t) * total, 1e-12);
      // The sign of b does not change the path.
      EXPECT_NEAR(GeodesicAngle(q, Slerp(a, neg_b, t)), 0.0, 1e-12);
    }
  }
  // Almost equal quaternions: no 0/0.
  const Eigen::Quaterniond a = AngleAxisToQuaternion(Eigen::Vector3d(0.1, 0.2, 0.3));
  const Eigen::Quaterniond b = AngleAxisToQuaternion(Eigen::Vector3d(0.1, 0.2, 0.3 + 1e-12));
  const Eigen::Quaterniond m = Slerp(a, b, 0.5);
  EXPECT_TRUE(m.coeffs().allFinite());
  EXPECT_LT(GeodesicAngle(m, a), 1e-12);
}

TEST(RotationTest, QuaternionLogAndExpAreInverse) {
  std::mt19937 rng(10);
  for (double theta : {0.0, 1e-9, 0.5, 3.0}) {
    const Eigen::Vector3d v = RandomAxis(&rng) * (theta / 2);
    const Eigen::Quaterniond q = QuaternionExp(v);
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    EXPECT_LT((QuaternionLog(q) - v).norm(), 1e-14);
    EXPECT_LT((QuaternionLog(Eigen::Quaterniond(-q.w(), -q.x(), -q.y(), -q.z())) - v).norm(),
              1e-14);
  }
}

TEST(RotationTest, SquadInterpolatesEndpointsAndMatchesSlerpOnUniformMotion) {
  // Constant angular velocity about one axis: the control points are the
  // key rotations themselves and squad is slerp.
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 1, 0).normalized();
  std::vector<Eigen::Quaterniond> q;
  for (int k = 0; k < 4; ++k) q.push_back(AngleAxisToQuaternion(axis * (0.4 * k)));
  const Eigen::Quaterniond s1 = SquadControlPoint(q[0], q[1], q[2]);
  const Eigen::Quaterniond s2 = SquadControlPoint(q[1], q[2], q[3]);
  EXPECT_LT(GeodesicAngle(s1, q[1]), 1e-14);
  for (double t : {0.0, 0.3, 0.5, 1.0}) {
    const Eigen::Quaterniond r = Squad(q[1], q[2], s1, s2, t);
    EXPECT_NEAR(r.norm(), 1.0, 1e-15);
    EXPECT_LT(GeodesicAngle(r, Slerp(q[1], q[2], t)), 1e-13) << t;
  }
  // Non-uniform motion: still exact at the keys, and different from slerp
  // in between.
  const Eigen::Quaterniond a = AngleAxisToQuaternion(Eigen::Vector3d(0, 0, 0));
  const Eigen::Quaterniond b = AngleAxisToQuaternion(Eigen::Vector3d(0.5, 0, 0));
  const Eigen::Quaterniond c = AngleAxisToQuaternion(Eigen::Vector3d(0.5, 0.8, 0));
  const Eigen::Quaterniond d = AngleAxisToQuaternion(Eigen::Vector3d(0.2, 0.8, 0.6));
  const Eigen::Quaterniond sb = SquadControlPoint(a, b, c);
  const Eigen::Quaterniond sc = SquadControlPoint(b, c, d);
  EXPECT_LT(GeodesicAngle(Squad(b, c, sb, sc, 0.0), b), 1e-14);
  EXPECT_LT(GeodesicAngle(Squad(b, c, sb, sc, 1.0), c), 1e-14);
  EXPECT_GT(GeodesicAngle(Squad(b, c, sb, sc, 0.5), Slerp(b, c, 0.5)), 1e-3);
}

TEST(RotationTest, FloatTemplatesAgreeWithDouble) {
  const float aa[3] = {0.3f, -0.4f, 1.2f};
  float R[9], d[6], back[9];
  AngleAxisToRotationMatrix(aa, R);
  RotationMatrixToSixd(R, d);
  EXPECT_TRUE(SixdToRotationMatrix(d, back));
  const Eigen::Matrix3d ref = AngleAxisToRotationMatrix(Eigen::Vector3d(0.3, -0.4, 1.2));
  for (int k = 0; k < 9; ++k) {
    EXPECT_NEAR(R[k], ref(k / 3, k % 3), 1e-6);
    EXPECT_NEAR(back[k], ref(k / 3, k % 3), 1e-6);
  }
}

}  // namespace
}  // namespace dsag::core
