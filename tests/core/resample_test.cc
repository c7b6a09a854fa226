#include "core/resample.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "core/error.h"
#include "core/rotation.h"

namespace dsag::core {
namespace {

const std::vector<double> kSignal = {0.3, -1.2, 2.5, 0.7, 1.9};

// Reference outputs of libtorch 1.13 torch::nn::functional::interpolate on
// kSignal in double precision: mode linear on a (1, 1, 5) tensor and mode
// bicubic on a (1, 1, 5, 1) tensor, size {T_out} / {T_out, 1}.
struct TorchCase {
  int64_t t_out;
  bool align_corners;
  std::vector<double> linear, bicubic;
};
const std::vector<TorchCase> kTorch = {
    {12,
     false,
     {0.29999999999999999, 0.11249999999999996, -0.51250000000000007, -1.1375, 0.18750000000000003,
      1.729166666666667, 2.1249999999999996, 1.375, 0.75000000000000033, 1.25, 1.7499999999999998,
      1.8999999999999999},
     {0.46463216145833375, 0.10532226562499997, -0.89342990451388915, -1.2574164496527782,
      0.087158203125, 1.9557743778935184, 2.4997016059027772, 1.460693359375, 0.68735894097222083,
      1.0622504340277765, 1.7561523437499997, 2.0317057291666649}},
    {12,
     true,
     {0.29999999999999999, -0.24545454545454545, -0.79090909090909089, -0.86363636363636387,
      0.48181818181818198, 1.8272727272727278, 2.1727272727272728, 1.5181818181818183,
      0.86363636363636342, 1.0272727272727273, 1.4636363636363641, 1.8999999999999999},
     {0.29999999999999999, -0.45529676934635516, -1.2250187828700221, -1.0005634861006762,
      0.46096919609316322, 2.0487227648384674, 2.5287377911344855, 1.6990608564988747,
      0.78643876784372502, 0.80548459804658201, 1.3689706987227659, 1.8999999999999999}},
    {3,
     false,
     {-0.20000000000000004, 2.5, 1.5000000000000004},
     {-0.37777777777777855, 2.5, 1.4222222222222238}},
    {3,
     true,
     {0.29999999999999999, 2.5, 1.8999999999999999},
     {0.29999999999999999, 2.5, 1.8999999999999999}},
};

TEST(ResampleTest, MatchesPytorchInterpolateLinearAndBicubic) {
  for (const TorchCase& c : kTorch) {
    ResampleOptions o;
    o.align_corners = c.align_corners;
    std::vector<double> out(c.t_out);
    o.values = ValueInterpolation::kLinear;
    ResampleValues(kSignal.data(), 5, 1, c.t_out, o, out.data());
    for (int64_t i = 0; i < c.t_out; ++i)
      EXPECT_NEAR(out[i], c.linear[i], 1e-14) << "linear " << c.t_out << " " << i;
    o.values = ValueInterpolation::kCubic;  // cubic_a defaults to PyTorch's -0.75.
    ResampleValues(kSignal.data(), 5, 1, c.t_out, o, out.data());
    for (int64_t i = 0; i < c.t_out; ++i)
      EXPECT_NEAR(out[i], c.bicubic[i], 1e-14) << "bicubic " << c.t_out << " " << i;
  }
}

TEST(ResampleTest, ValuesOfAFrameStayTogether) {
  // Two values per frame: the second is the first times -2, in every mode.
  std::vector<double> in;
  for (double v : kSignal) {
    in.push_back(v);
    in.push_back(-2 * v);
  }
  for (auto mode : {ValueInterpolation::kLinear, ValueInterpolation::kCubic}) {
    ResampleOptions o;
    o.values = mode;
    std::vector<double> out(2 * 17);
    ResampleValues(in.data(), 5, 2, 17, o, out.data());
    for (int i = 0; i < 17; ++i) EXPECT_NEAR(out[2 * i + 1], -2 * out[2 * i], 1e-14);
  }
}

TEST(ResampleTest, LinearIsExactOnRampsAndCatmullRomOnQuadratics) {
  const int64_t t_in = 20, t_out = 77;
  auto ramp = [](double t) { return 1.5 - 0.25 * t; };
  auto quad = [](double t) { return 2.0 + 0.5 * t - 0.1 * t * t; };
  std::vector<double> r(t_in), q(t_in), out(t_out);
  for (int64_t t = 0; t < t_in; ++t) {
    r[t] = ramp(t);
    q[t] = quad(t);
  }
  for (bool align : {false, true}) {
    ResampleOptions o;
    o.align_corners = align;
    ResampleValues(r.data(), t_in, 1, t_out, o, out.data());
    for (int64_t i = 0; i < t_out; ++i) {
      const double s = std::clamp(SourceFrame(i, t_in, t_out, align, true), 0.0, t_in - 1.0);
      EXPECT_NEAR(out[i], ramp(s), 1e-13) << i;
    }
    o.values = ValueInterpolation::kCubic;
    o.cubic_a = -0.5;
    ResampleValues(q.data(), t_in, 1, t_out, o, out.data());
    int interior = 0;
    for (int64_t i = 0; i < t_out; ++i) {
      const double s = SourceFrame(i, t_in, t_out, align, false);
      // All four taps inside the signal: no clamping involved.
      if (s < 1 || s > t_in - 3) continue;
      EXPECT_NEAR(out[i], quad(s), 1e-12) << i;
      ++interior;
    }
    EXPECT_GT(interior, 60);
  }
}

TEST(ResampleTest, CubicKeepsConstantsForAnyParameter) {
  const std::vector<double> c(9, 0.42);
  for (double a : {-0.75, -0.5, -1.0}) {
    ResampleOptions o;
    o.values = ValueInterpolation::kCubic;
    o.cubic_a = a;
    std::vector<double> out(31);
    ResampleValues(c.data(), 9, 1, 31, o, out.data());
    for (double v : out) EXPECT_NEAR(v, 0.42, 1e-15);
  }
}

TEST(ResampleTest, EqualLengthsAreTheIdentity) {
  std::mt19937 rng(21);
  std::normal_distribution<float> normal;
  std::vector<float> v(13 * 7), r(13 * 4 * 6), out_v(v.size()), out_r(r.size());
  for (float& x : v) x = normal(rng);
  for (float& x : r) x = normal(rng);  // Not even orthonormal: copied as is.
  for (auto mode : {ValueInterpolation::kLinear, ValueInterpolation::kCubic}) {
    ResampleOptions o;
    o.values = mode;
    ResampleValues(v.data(), 13, 7, 13, o, out_v.data());
    EXPECT_EQ(std::memcmp(v.data(), out_v.data(), v.size() * sizeof(float)), 0);
  }
  for (auto mode : {RotationInterpolation::kSlerp, RotationInterpolation::kSquad,
                    RotationInterpolation::kSixdLinear, RotationInterpolation::kSixdCubic}) {
    ResampleOptions o;
    o.rotations = mode;
    ResampleRotations6d(r.data(), 13, 4, 13, o, out_r.data());
    EXPECT_EQ(std::memcmp(r.data(), out_r.data(), r.size() * sizeof(float)), 0);
  }
}

TEST(ResampleTest, EndpointsAreClampedNotExtrapolated) {
  // A single frame repeats; a linear upsample stays inside the input range.
  const double one[2] = {3.0, -1.0};
  std::vector<double> out(2 * 5);
  for (auto mode : {ValueInterpolation::kLinear, ValueInterpolation::kCubic}) {
    ResampleOptions o;
    o.values = mode;
    ResampleValues(one, 1, 2, 5, o, out.data());
    for (int i = 0; i < 5; ++i) {
      EXPECT_NEAR(out[2 * i], 3.0, 4e-15);
      EXPECT_NEAR(out[2 * i + 1], -1.0, 4e-15);
    }
  }
  ResampleOptions o;
  std::vector<double> up(40);
  ResampleValues(kSignal.data(), 5, 1, 40, o, up.data());
  EXPECT_EQ(up.front(), kSignal.front());
  EXPECT_EQ(up.back(), kSignal.back());
  for (double v : up) {
    EXPECT_GE(v, -1.2);
    EXPECT_LE(v, 2.5);
  }
  std::vector<double> none;
  ResampleValues(kSignal.data(), 5, 1, 0, o, none.data());  // Zero frames out is fine.
}

TEST(ResampleTest, RejectsBadSizesAndOptions) {
  ResampleOptions o;
  std::vector<double> out(10);
  EXPECT_THROW(ResampleValues(kSignal.data(), 0, 1, 2, o, out.data()), UsageError);
  EXPECT_THROW(ResampleValues(kSignal.data(), 5, 1, -1, o, out.data()), UsageError);
  o.cubic_a = 0.5;
  EXPECT_NE(o.Check(), "");
  EXPECT_THROW(ResampleValues(kSignal.data(), 5, 1, 2, o, out.data()), UsageError);
  o.cubic_a = std::nan("");
  EXPECT_NE(o.Check(), "");
  EXPECT_EQ(ResampleOptions().Check(), "");
  EXPECT_EQ(ResampleOptions::DsagUpsampling().Check(), "");
}

Sixd SixdOf(const Eigen::Vector3d& aa) {
  return RotationMatrixToSixd(AngleAxisToRotationMatrix(aa));
}

double OrthonormalityError(const double* d) {
  // Columns (d0, d2, d4) and (d1, d3, d5) must be unit and orthogonal.
  const double c00 = d[0] * d[0] + d[2] * d[2] + d[4] * d[4];
  const double c11 = d[1] * d[1] + d[3] * d[3] + d[5] * d[5];
  const double c01 = d[0] * d[1] + d[2] * d[3] + d[4] * d[5];
  return std::abs(c00 - 1) + std::abs(c11 - 1) + std::abs(c01);
}

Eigen::Matrix3d MatrixAt(const std::vector<double>& sixd, int64_t r) {
  Sixd d;
  for (int k = 0; k < 6; ++k) d[k] = sixd[6 * r + k];
  return SixdToRotationMatrix(d);
}

TEST(ResampleTest, SlerpStaysUnitAndOnTheGeodesic) {
  // Two keys 2 rad apart about one axis, align_corners: output i is at
  // i / 8 of the way.
  const Eigen::Vector3d axis = Eigen::Vector3d(1, -2, 0.5).normalized();
  std::vector<double> in(12);
  const Sixd a = SixdOf(0.3 * axis), b = SixdOf(2.3 * axis);
  for (int k = 0; k < 6; ++k) {
    in[k] = a[k];
    in[6 + k] = b[k];
  }
  ResampleOptions o;
  o.align_corners = true;
  std::vector<double> out(9 * 6);
  EXPECT_EQ(ResampleRotations6d(in.data(), 2, 1, 9, o, out.data()), 0);
  for (int i = 0; i < 9; ++i) {
    EXPECT_LT(OrthonormalityError(&out[6 * i]), 1e-15);
    const Eigen::Vector3d aa = RotationMatrixToAngleAxis(MatrixAt(out, i));
    EXPECT_LT((aa - (0.3 + 2.0 * i / 8) * axis).norm(), 1e-13) << i;
  }
  // Random keys: every output lies on the geodesic between its neighbours.
  std::mt19937 rng(22);
  std::normal_distribution<double> normal(0, 1.0);
  const int64_t t_in = 6, n = 3, t_out = 23;
  std::vector<double> keys(t_in * n * 6);
  for (int64_t r = 0; r < t_in * n; ++r) {
    const Sixd d = SixdOf(Eigen::Vector3d(normal(rng), normal(rng), normal(rng)));
    for (int k = 0; k < 6; ++k) keys[6 * r + k] = d[k];
  }
  o.align_corners = false;
  std::vector<double> res(t_out * n * 6);
  ResampleRotations6d(keys.data(), t_in, n, t_out, o, res.data());
  for (int64_t i = 0; i < t_out; ++i) {
    const double s = SourceFrame(i, t_in, t_out, false, true);
    const int64_t i0 = std::min<int64_t>(static_cast<int64_t>(s), t_in - 1);
    const int64_t i1 = std::min<int64_t>(i0 + 1, t_in - 1);
    for (int64_t j = 0; j < n; ++j) {
      EXPECT_LT(OrthonormalityError(&res[6 * (i * n + j)]), 1e-15);
      const Eigen::Matrix3d R = MatrixAt(res, i * n + j);
      const Eigen::Matrix3d A = MatrixAt(keys, i0 * n + j), B = MatrixAt(keys, i1 * n + j);
      EXPECT_NEAR(GeodesicAngle(A, R) + GeodesicAngle(R, B), GeodesicAngle(A, B), 1e-12);
      if (i1 != i0) {
        EXPECT_NEAR(GeodesicAngle(A, R), (s - i0) * GeodesicAngle(A, B), 1e-12);
      }
    }
  }
}

// Largest change of angular step at the key frames of an upsample with
// `every` output steps per input step.
double KeyFrameKink(const std::vector<double>& sixd, int64_t t_out, int64_t every) {
  double worst = 0;
  for (int64_t m = every; m + 1 < t_out; m += every) {
    const Eigen::Matrix3d a = MatrixAt(sixd, m - 1), b = MatrixAt(sixd, m),
                          c = MatrixAt(sixd, m + 1);
    // Steps in the global frame, so that they compare across frames.
    const Eigen::Vector3d before = RotationMatrixToAngleAxis(b * a.transpose());
    const Eigen::Vector3d after = RotationMatrixToAngleAxis(c * b.transpose());
    worst = std::max(worst, (after - before).norm());
  }
  return worst;
}

TEST(ResampleTest, SquadPassesThroughKeysAndRemovesKinks) {
  const std::vector<Eigen::Vector3d> keys_aa = {
      {0, 0, 0}, {0.6, 0.1, 0}, {0.7, 0.9, 0.2}, {0.1, 1.2, 0.9}, {-0.4, 0.8, 1.3}};
  const int64_t t_in = 5;
  std::vector<double> keys(t_in * 6);
  for (int64_t t = 0; t < t_in; ++t) {
    const Sixd d = SixdOf(keys_aa[t]);
    for (int k = 0; k < 6; ++k) keys[6 * t + k] = d[k];
  }
  // Kinks at the keys, sampled 8 and 32 times per segment: a corner (slerp)
  // shrinks like the step, a C1 curve (squad) like its square.
  double kink_slerp[2], kink_squad[2];
  for (int f = 0; f < 2; ++f) {
    const int64_t every = f == 0 ? 8 : 32, t_out = (t_in - 1) * every + 1;
    ResampleOptions o;
    o.align_corners = true;
    std::vector<double> slerp(t_out * 6), squad(t_out * 6);
    ResampleRotations6d(keys.data(), t_in, 1, t_out, o, slerp.data());
    o.rotations = RotationInterpolation::kSquad;
    ResampleRotations6d(keys.data(), t_in, 1, t_out, o, squad.data());
    for (int64_t t = 0; t < t_in; ++t)
      EXPECT_LT(GeodesicAngle(MatrixAt(squad, t * every), MatrixAt(keys, t)), 1e-12) << t;
    for (int64_t i = 0; i < t_out; ++i) EXPECT_LT(OrthonormalityError(&squad[6 * i]), 1e-15);
    kink_slerp[f] = KeyFrameKink(slerp, t_out, every);
    kink_squad[f] = KeyFrameKink(squad, t_out, every);
  }
  EXPECT_GT(kink_slerp[1], 0.02);
  EXPECT_LT(kink_slerp[0] / kink_slerp[1], 5.0);
  EXPECT_GT(kink_squad[0] / kink_squad[1], 12.0);
  EXPECT_LT(kink_squad[1], 0.1 * kink_slerp[1]);
}

TEST(ResampleTest, SixdInterpolationIsReorthonormalised) {
  std::mt19937 rng(23);
  std::normal_distribution<double> normal(0, 0.8);
  const int64_t t_in = 7, n = 4, t_out = 25;
  std::vector<double> keys(t_in * n * 6);
  for (int64_t r = 0; r < t_in * n; ++r) {
    const Sixd d = SixdOf(Eigen::Vector3d(normal(rng), normal(rng), normal(rng)));
    for (int k = 0; k < 6; ++k) keys[6 * r + k] = 1.7 * d[k];  // Scale is irrelevant.
  }
  for (int k = 0; k < 6; ++k) keys[6 * 9 + k] = 0;  // One degenerate input.
  for (auto mode : {RotationInterpolation::kSixdLinear, RotationInterpolation::kSixdCubic,
                    RotationInterpolation::kSlerp, RotationInterpolation::kSquad}) {
    ResampleOptions o;
    o.rotations = mode;
    std::vector<double> out(t_out * n * 6);
    EXPECT_EQ(ResampleRotations6d(keys.data(), t_in, n, t_out, o, out.data()), 1);
    for (int64_t r = 0; r < t_out * n; ++r) {
      for (int k = 0; k < 6; ++k) ASSERT_TRUE(std::isfinite(out[6 * r + k]));
      EXPECT_LT(OrthonormalityError(&out[6 * r]), 1e-14);
    }
    // Float storage agrees with double to float precision.
    std::vector<float> kf(keys.begin(), keys.end()), of(out.size());
    ResampleRotations6d(kf.data(), t_in, n, t_out, o, of.data());
    for (size_t k = 0; k < out.size(); ++k) EXPECT_NEAR(of[k], out[k], 1e-5);
  }
  // 6D linear between two keys about one axis moves monotonically along it.
  std::vector<double> two(12);
  const Sixd a = SixdOf({0, 0, 0.2}), b = SixdOf({0, 0, 1.4});
  for (int k = 0; k < 6; ++k) {
    two[k] = a[k];
    two[6 + k] = b[k];
  }
  ResampleOptions o;
  o.rotations = RotationInterpolation::kSixdLinear;
  o.align_corners = true;
  std::vector<double> out(5 * 6);
  ResampleRotations6d(two.data(), 2, 1, 5, o, out.data());
  double last = 0.2 - 1e-12;
  for (int i = 0; i < 5; ++i) {
    const Eigen::Vector3d aa = RotationMatrixToAngleAxis(MatrixAt(out, i));
    EXPECT_NEAR(aa.head<2>().norm(), 0.0, 1e-14);
    EXPECT_GT(aa.z(), last);
    last = aa.z();
  }
  EXPECT_NEAR(last, 1.4, 1e-14);
}

TEST(ResampleTest, ActorAndSequenceResampleEveryField) {
  const int J = 3;
  const int64_t T = 4;
  ActorMotion a;
  for (int64_t t = 0; t < T; ++t) {
    for (int j = 0; j < J; ++j) {
      const Sixd d = SixdOf({0.1 * t, 0, 0.2 * j});
      for (int k = 0; k < 6; ++k) a.rotations_6d.push_back(static_cast<float>(d[k]));
      for (int k = 0; k < 3; ++k) a.joints.push_back(static_cast<float>(t + j + k));
    }
    for (int k = 0; k < 3; ++k) a.root.push_back(static_cast<float>(2 * t));
  }
  a.valid = {1, 1, 0, 1};
  a.rest_offsets.assign(J * 3, 0.5f);
  ResampleOptions o;
  o.align_corners = true;
  const ActorMotion b = ResampleActor(a, J, T, 7, o);
  ASSERT_EQ(b.rotations_6d.size(), 7u * J * 6);
  ASSERT_EQ(b.joints.size(), 7u * J * 3);
  ASSERT_EQ(b.root.size(), 7u * 3);
  EXPECT_EQ(b.rest_offsets, a.rest_offsets);
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(b.root[3 * i], i, 1e-6);  // 2 t at t = i / 2.
  // Output frames at t = 0, 0.5, 1, 1.5, 2, 2.5, 3: valid when the frames
  // with non-zero weight are.
  EXPECT_EQ(b.valid, (std::vector<uint8_t>{1, 1, 1, 0, 0, 0, 1}));

  Sequence s;
  s.name = "S001C001P001R001A001";
  s.num_frames = static_cast<int>(T);
  s.fps = 30;
  s.actors = {a, a};
  const Sequence u = ResampleSequence(s, J, 16, o);
  EXPECT_EQ(u.num_frames, 16);
  EXPECT_DOUBLE_EQ(u.fps, 120.0);
  ASSERT_EQ(u.actors.size(), 2u);
  EXPECT_EQ(u.actors[1].root.size(), 16u * 3);

  ActorMotion broken = a;
  broken.joints.pop_back();
  try {
    ResampleSequence({s.name, 0, static_cast<int>(T), 30.0, -1, -1, -1, -1, {a, broken}, {}, {}}, J,
                     8, o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "joints");
    EXPECT_NE(e.source().find("actor 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ResampleActor(broken, J, T, 8, o), InputError);
}

}  // namespace
}  // namespace dsag::core
