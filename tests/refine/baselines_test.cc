#include "refine/baselines.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/rotation.h"

namespace dsag::refine {
namespace {

std::string Python() {
  if (const char* python = std::getenv("DSAG_PYTHON")) return python;
  return "/usr/bin/python3";
}

// Runs a Python program given on the command line; returns its stdout.
std::string RunPython(const std::string& code) {
  const std::string command = Python() + " -c '" + code + "'";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) return "";
  std::string out;
  std::array<char, 4096> buffer;
  size_t got;
  while ((got = fread(buffer.data(), 1, buffer.size(), pipe.get())) > 0)
    out.append(buffer.data(), got);
  return out;
}

TEST(BaselinesTest, SavitzkyGolayWeightsAreTheClassicCoefficients) {
  const std::vector<double> w = SavitzkyGolayWeights(7, 2, 3);
  const double expected[7] = {-2, 3, 6, 7, 6, 3, -2};
  ASSERT_EQ(w.size(), 7u);
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(w[i], expected[i] / 21.0, 1e-14) << i;
  EXPECT_THROW(SavitzkyGolayWeights(7, 7, 3), core::UsageError);
}

TEST(BaselinesTest, SavitzkyGolayKeepsQuadraticsExactlyUpToTheEnds) {
  std::vector<double> x(20);
  for (int i = 0; i < 20; ++i) x[i] = 0.5 + 0.3 * i - 0.02 * i * i;
  std::vector<double> y = x;
  SavitzkyGolaySmooth(y.data(), 20, 1, 1, 7, 2);
  for (int i = 0; i < 20; ++i) EXPECT_NEAR(y[i], x[i], 1e-12) << i;
  // Shorter than the window: the fit uses every sample (order capped).
  std::vector<double> s = {1, 2, 4};
  SavitzkyGolaySmooth(s.data(), 3, 1, 1, 7, 2);
  EXPECT_NEAR(s[0], 1, 1e-12);
  EXPECT_NEAR(s[2], 4, 1e-12);
}

TEST(BaselinesTest, SavitzkyGolayMatchesScipyInterpMode) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  std::vector<double> x(25);
  std::ostringstream list;
  list.precision(17);
  for (size_t i = 0; i < x.size(); ++i) {
    x[i] = n(rng);
    list << (i ? "," : "") << x[i];
  }
  const std::string out = RunPython(
      "from scipy.signal import savgol_filter; import numpy as np; "
      "y = savgol_filter(np.array([" +
      list.str() +
      "]), 7, 2, mode=\"interp\"); "
      "print(\" \".join(repr(float(v)) for v in y))");
  std::istringstream in(out);
  std::vector<double> expected;
  for (double v; in >> v;) expected.push_back(v);
  ASSERT_EQ(expected.size(), x.size()) << "scipy output: " << out;
  SavitzkyGolaySmooth(x.data(), static_cast<int64_t>(x.size()), 1, 1, 7, 2);
  for (size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(x[i], expected[i], 1e-12) << i;
}

TEST(BaselinesTest, OneEuroIsTheAdaptiveLowPassOfCasiez) {
  // beta = 0: a first-order low-pass with alpha = 1 / (1 + tau / Te).
  const double fps = 30, cutoff = 1.0;
  const double tau = 1 / (2 * 3.14159265358979323846 * cutoff);
  const double alpha = 1 / (1 + tau * fps);
  std::vector<double> x = {0, 1, 1, 1, 1};
  OneEuroSmooth(x.data(), 5, 1, 1, fps, cutoff, 0.0, 1.0);
  double expected = 0;
  for (int i = 1; i < 5; ++i) {
    expected += alpha * (1 - expected);
    EXPECT_NEAR(x[i], expected, 1e-14) << i;
  }
  // A fast move raises the cut-off with beta > 0: less lag.
  std::vector<double> slow = {0, 1, 1, 1}, fast = {0, 1, 1, 1};
  OneEuroSmooth(slow.data(), 4, 1, 1, fps, cutoff, 0.0, 1.0);
  OneEuroSmooth(fast.data(), 4, 1, 1, fps, cutoff, 1.0, 1.0);
  EXPECT_GT(fast[3], slow[3]);
  // A constant stays constant.
  std::vector<double> c(10, 2.5);
  OneEuroSmooth(c.data(), 10, 1, 1, fps, cutoff, 0.5, 1.0);
  for (double v : c) EXPECT_DOUBLE_EQ(v, 2.5);
}

TEST(BaselinesTest, RotationsAreFilteredAcrossQuaternionSignFlips) {
  // A rotation near 180 degrees whose jitter flips the sign of w from frame
  // to frame; averaging raw quaternions would cancel them out.
  const int T = 12, J = 1;
  std::vector<double> R(T * 9), root(T * 3, 0.0);
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 3).normalized();
  for (int t = 0; t < T; ++t) {
    const double angle = 3.14159265358979323846 + (t % 2 ? 0.01 : -0.01);
    const Eigen::Matrix3d M = core::AngleAxisToRotationMatrix(Eigen::Vector3d(axis * angle));
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) R[9 * t + 3 * i + j] = M(i, j);
  }
  const std::vector<uint8_t> usable(T, 1);
  const std::vector<Segment> segments = {{0, T}};
  RefineOptions options;
  for (Baseline b : {Baseline::kSavitzkyGolay, Baseline::kOneEuro}) {
    std::vector<double> out = R, out_root = root;
    SmoothSegments(b, options, 30.0, J, segments, usable, &out, &out_root);
    const Eigen::Matrix3d pi =
        core::AngleAxisToRotationMatrix(Eigen::Vector3d(axis * 3.14159265358979323846));
    for (int t = 2; t < T - 2; ++t) {
      Eigen::Matrix3d M;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) M(i, j) = out[9 * t + 3 * i + j];
      EXPECT_LT(core::GeodesicAngle(M, pi), 0.011) << t;
    }
  }
}

TEST(BaselinesTest, GapsAreFilledBeforeFiltering) {
  const int T = 9;
  std::vector<double> R(T * 9, 0.0), root(T * 3);
  for (int t = 0; t < T; ++t) {
    R[9 * t] = R[9 * t + 4] = R[9 * t + 8] = 1;
    root[3 * t] = t;  // A ramp: Savitzky-Golay keeps it exactly.
  }
  std::vector<uint8_t> usable(T, 1);
  usable[4] = 0;
  root[3 * 4] = 1e6;  // Garbage in the missing frame must not leak.
  SmoothSegments(Baseline::kSavitzkyGolay, RefineOptions(), 30.0, 1, {{0, T}}, usable, &R, &root);
  for (int t = 0; t < T; ++t) EXPECT_NEAR(root[3 * t], t, 1e-9) << t;
}

}  // namespace
}  // namespace dsag::refine
