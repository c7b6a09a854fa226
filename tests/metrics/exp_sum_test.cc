#include "metrics/exp_sum.h"

#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <random>
#include <vector>

namespace dsag::metrics {
namespace {

double Ulps(double ours, double reference) {
  return std::abs(ours - reference) / (std::nextafter(reference, INFINITY) - reference);
}

TEST(ExpSumTest, WithinOneUlpOfGlibcOverTheKernelRange) {
  std::mt19937_64 engine(1);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<double> d(4099), out(d.size());
  double worst = 0.0;
  for (int scale = -9; scale <= 2; ++scale) {
    for (double& v : d) v = 7.08 * std::pow(10.0, scale) * uniform(engine);
    ScaledExp(d.data(), static_cast<int64_t>(d.size()), -1.0, out.data());
    for (size_t i = 0; i < d.size(); ++i) worst = std::max(worst, Ulps(out[i], std::exp(-d[i])));
  }
  EXPECT_LE(worst, 1.0);
}

TEST(ExpSumTest, ExactAtZeroAndZeroBelowTheSmallestNormal) {
  const double d[4] = {0.0, 708.0, 708.5, 1e6};
  double out[4];
  ScaledExp(d, 4, -1.0, out);
  EXPECT_EQ(out[0], 1.0);
  EXPECT_GE(out[1], DBL_MIN);
  EXPECT_LE(Ulps(out[1], std::exp(-708.0)), 1.0);
  EXPECT_EQ(out[2], 0.0);  // exp(-708.5) is subnormal.
  EXPECT_EQ(out[3], 0.0);
}

TEST(ExpSumTest, SumUsesFourInterleavedPartialSums) {
  std::mt19937_64 engine(2);
  std::uniform_real_distribution<double> uniform(0.0, 30.0);
  for (int64_t n : {1, 3, 64, 65, 130, 1000}) {
    std::vector<double> d(n), out(n);
    for (double& v : d) v = uniform(engine);
    ScaledExp(d.data(), n, -0.37, out.data());
    double partial[4] = {0, 0, 0, 0};
    for (int64_t i = 0; i < n; ++i) partial[(i % 64) & 3] += out[i];
    EXPECT_EQ(SumScaledExp(d.data(), n, -0.37),
              (partial[0] + partial[1]) + (partial[2] + partial[3]))
        << n;
  }
}

}  // namespace
}  // namespace dsag::metrics
