#include "metrics/exp_sum.h"

#include <algorithm>
#include <cstring>

namespace dsag::metrics {
namespace {

constexpr int kChunk = 64;

// One vectorisable loop: no calls, no branches once if-converted.
__attribute__((target_clones("avx2", "default"))) void ExpChunk(const double* d, int n, double c,
                                                                double* out) {
  const double kLog2e = 1.4426950408889634074;
  // ln 2 split so that k * kLn2Hi is exact for |k| < 2^20 (fdlibm's constants).
  const double kLn2Hi = 6.93147180369123816490e-01;
  const double kLn2Lo = 1.90821492927058770002e-10;
  const double kMagic = 6755399441055744.0;    // 1.5 * 2^52: adding it rounds to an integer.
  const double kLowest = -708.39641853226408;  // ln DBL_MIN: 2^k stays a normal number.
  int64_t magic_bits;
  std::memcpy(&magic_bits, &kMagic, sizeof magic_bits);
  for (int i = 0; i < n; ++i) {
    const double x0 = c * d[i];
    const double x = x0 < kLowest ? kLowest : x0;
    const double t = x * kLog2e + kMagic;
    const double k = t - kMagic;                     // round(x / ln 2).
    const double r = (x - k * kLn2Hi) - k * kLn2Lo;  // |r| <= ln 2 / 2.
    // Taylor series to r^13: truncation below 5e-18 for |r| <= 0.35.
    double p = 1.0 / 6227020800.0;
    p = p * r + 1.0 / 479001600.0;
    p = p * r + 1.0 / 39916800.0;
    p = p * r + 1.0 / 3628800.0;
    p = p * r + 1.0 / 362880.0;
    p = p * r + 1.0 / 40320.0;
    p = p * r + 1.0 / 5040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    // 2^k from the integer in t's low mantissa bits.
    int64_t t_bits;
    std::memcpy(&t_bits, &t, sizeof t_bits);
    const int64_t scale_bits = (t_bits - magic_bits + 1023) << 52;
    double scale;
    std::memcpy(&scale, &scale_bits, sizeof scale);
    out[i] = x0 < kLowest ? 0.0 : p * scale;
  }
}

}  // namespace

void ScaledExp(const double* d, int64_t n, double c, double* out) {
  for (int64_t i0 = 0; i0 < n; i0 += kChunk)
    ExpChunk(d + i0, static_cast<int>(std::min<int64_t>(kChunk, n - i0)), c, out + i0);
}

double SumScaledExp(const double* d, int64_t n, double c) {
  double buffer[kChunk];
  double partial[4] = {0.0, 0.0, 0.0, 0.0};
  for (int64_t i0 = 0; i0 < n; i0 += kChunk) {
    const int m = static_cast<int>(std::min<int64_t>(kChunk, n - i0));
    ExpChunk(d + i0, m, c, buffer);
    for (int j = 0; j < m; ++j) partial[j & 3] += buffer[j];
  }
  return (partial[0] + partial[1]) + (partial[2] + partial[3]);
}

}  // namespace dsag::metrics
