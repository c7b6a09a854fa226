// Fréchet distance between Gaussian fits of two feature sets
// (mseitzer/pytorch-fid calculate_frechet_distance; PROTOCOL.md §5).
//
// FID = |mu1 - mu2|^2 + tr S1 + tr S2 - 2 tr sqrt(S1 S2), ground truth first.
// tr sqrt(S1 S2) is computed as sum_i sqrt(l_i) over the eigenvalues of the
// symmetric S1^1/2 S2 S1^1/2 (S1^1/2 from S1's eigendecomposition), which has
// the same spectrum as S1 S2 and stays real and stable when a covariance is
// rank-deficient. The reference's two checks on scipy's sqrtm are mimicked:
// when an eigensolver fails or the result is not finite, eps * I is added to
// both covariances and the computation retried once; a negative eigenvalue l
// stands for the imaginary part sqrt(-l) sqrtm would produce, and one above
// the tolerance is an error, as pytorch-fid raises.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "metrics/mmd.h"

namespace dsag::metrics {

struct GaussianStats {
  Eigen::VectorXd mu;     // D.
  Eigen::MatrixXd sigma;  // D x D, ddof 1 (np.cov).
  int64_t count = 0;      // Rows the statistics were computed from; 0 when loaded.
};

// Mean and covariance (ddof 1) of (N, D) rows in float64. N < 2 is a
// core::InputError naming `source`.
GaussianStats ComputeGaussianStats(const Eigen::Ref<const RowMatrix>& features,
                                   const std::string& source);

struct FrechetOptions {
  double eps = 1e-6;            // Added to both diagonals on the retry (pytorch-fid's eps).
  double max_imaginary = 1e-3;  // pytorch-fid's atol on the imaginary part.

  // "" when valid, else the reason.
  std::string Check() const;
};

struct FrechetResult {
  double fid = 0.0;
  double mean_term = 0.0;   // |mu1 - mu2|^2.
  double trace_sqrt = 0.0;  // tr sqrt(S1 S2) as used.
  bool eps_retry = false;   // The eps * I retry was needed.
  double imaginary = 0.0;   // sqrt(-min eigenvalue) where negative, else 0.
  double raw_fid = 0.0;     // The formula's value before clamping.
  bool clamped = false;     // raw_fid was negative (rounding) and fid is 0.
};

// Throws core::InputError when dimensions differ, a covariance is not square,
// symmetric or finite, or the imaginary check fails; names the two sources.
FrechetResult FrechetDistance(const GaussianStats& real, const GaussianStats& generated,
                              const FrechetOptions& options, const std::string& real_name = "real",
                              const std::string& generated_name = "generated");

}  // namespace dsag::metrics
