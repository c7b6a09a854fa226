// Vectorised sums of exp(c * d[i]), the inner loop of the MMD kernels.
//
// Eigen's SSE2 exp uses a division and ran slower than glibc's scalar exp; this
// one is a Cody-Waite reduction plus a degree-13 Taylor polynomial, written so
// that GCC vectorises it (the file is built with -fno-trapping-math and
// -fvect-cost-model=dynamic), with an AVX2 clone picked at load time. Without
// FMA contraction or reassociation every clone gives the same bits, so results
// do not depend on the CPU's vector width. Accuracy is within 1 ulp of glibc's
// exp; results below DBL_MIN (x < ln DBL_MIN, about -708.4) are returned as 0
// rather than as subnormals.
#pragma once

#include <cstdint>

namespace dsag::metrics {

// out[i] = exp(c * d[i]) for c * d[i] <= 0 (finite).
void ScaledExp(const double* d, int64_t n, double c, double* out);

// sum over i of exp(c * d[i]), added in a fixed order (four interleaved partial
// sums), so the result is the same for any caller and thread.
double SumScaledExp(const double* d, int64_t n, double c);

}  // namespace dsag::metrics
