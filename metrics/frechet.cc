#include "metrics/frechet.h"

#include <fmt/core.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <optional>

#include "core/error.h"

namespace dsag::metrics {
namespace {

struct TraceSqrt {
  double trace = 0.0;
  double min_eigenvalue = 0.0;
};

// tr sqrt(S1 S2) via the symmetric S1^1/2 S2 S1^1/2; nullopt when an
// eigensolver fails or the result is not finite (the reference's retry case).
//
// A covariance's eigenvalues below numpy's matrix_rank tolerance
// (max |l| * D * eps) are rounding noise of a rank-deficient matrix: they are
// its numerical nullity. The product then has at least that many zero
// eigenvalues, and exactly that many of its smallest are dropped, because their
// square roots (about 1e-7 for noise of 1e-14) would bias the trace upwards.
// Every other eigenvalue counts, however small (negative ones clipped at 0), as
// scipy's sqrtm in the reference counts it: dropping small but real
// eigenvalues of a full-rank product moved a near-zero FID by 3e-4 relative.
Eigen::Index NumericalNullity(const Eigen::VectorXd& eigenvalues) {
  if (eigenvalues.size() == 0) return 0;
  const double tolerance = eigenvalues.cwiseAbs().maxCoeff() *
                           static_cast<double>(eigenvalues.size()) *
                           std::numeric_limits<double>::epsilon();
  return (eigenvalues.array() <= tolerance).count();
}

std::optional<TraceSqrt> TraceSqrtProduct(const Eigen::MatrixXd& s1, const Eigen::MatrixXd& s2) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> first(s1);
  if (first.info() != Eigen::Success) return std::nullopt;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> second(s2, Eigen::EigenvaluesOnly);
  if (second.info() != Eigen::Success) return std::nullopt;
  const Eigen::Index null1 = NumericalNullity(first.eigenvalues());
  const Eigen::Index nullity = std::max(null1, NumericalNullity(second.eigenvalues()));
  // Eigen returns eigenvalues in ascending order: the first null1 are the noise.
  Eigen::VectorXd root = first.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  root.head(null1).setZero();
  const Eigen::MatrixXd s1_half =
      first.eigenvectors() * root.asDiagonal() * first.eigenvectors().transpose();
  Eigen::MatrixXd m = s1_half * s2 * s1_half;
  m = 0.5 * (m + m.transpose()).eval();
  if (!m.allFinite()) return std::nullopt;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> product(m, Eigen::EigenvaluesOnly);
  if (product.info() != Eigen::Success) return std::nullopt;
  const Eigen::VectorXd& l = product.eigenvalues();
  TraceSqrt out;
  out.min_eigenvalue = l.size() ? l.minCoeff() : 0.0;
  for (Eigen::Index i = std::min<Eigen::Index>(nullity, l.size()); i < l.size(); ++i)
    out.trace += std::sqrt(std::max(l[i], 0.0));
  if (!std::isfinite(out.trace)) return std::nullopt;
  return out;
}

void CheckStats(const GaussianStats& stats, const std::string& name) {
  const Eigen::Index d = stats.mu.size();
  if (d == 0) throw core::InputError(name, "mu", "expected at least one dimension, found 0");
  if (stats.sigma.rows() != d || stats.sigma.cols() != d)
    throw core::InputError(name, "sigma",
                           fmt::format("expected shape ({0}, {0}) to match mu, found ({1}, {2})", d,
                                       stats.sigma.rows(), stats.sigma.cols()));
  if (!stats.mu.allFinite()) throw core::InputError(name, "mu", "contains NaN or inf");
  if (!stats.sigma.allFinite()) throw core::InputError(name, "sigma", "contains NaN or inf");
  const double scale = stats.sigma.cwiseAbs().maxCoeff();
  const double asymmetry = (stats.sigma - stats.sigma.transpose()).cwiseAbs().maxCoeff();
  // 1e-6 relative: float32 statistics that pytorch-fid accepts still load.
  if (asymmetry > 1e-6 * std::max(scale, 1e-300))
    throw core::InputError(
        name, "sigma",
        fmt::format("expected a symmetric covariance, found max |S - S^T| = {:.3g}", asymmetry));
  // A covariance is positive semi-definite; a negative eigenvalue beyond
  // rounding (1e-6 of the largest) means the file holds no covariance, and the
  // formula would give a wrong, even negative, distance. Statistics computed
  // from features here (count > 0) are semi-definite by construction.
  if (stats.count > 0) return;
  const Eigen::MatrixXd symmetric = 0.5 * (stats.sigma + stats.sigma.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(symmetric, Eigen::EigenvaluesOnly);
  if (solver.info() != Eigen::Success)
    throw core::InputError(name, "sigma", "the eigenvalues of the covariance cannot be computed");
  const Eigen::VectorXd& l = solver.eigenvalues();
  const double largest = l.cwiseAbs().maxCoeff();
  if (l.minCoeff() < -1e-6 * largest)
    throw core::InputError(
        name, "sigma",
        fmt::format("expected a positive semi-definite covariance, found eigenvalue {:.6g} "
                    "(largest |eigenvalue| {:.6g})",
                    l.minCoeff(), largest));
}

}  // namespace

GaussianStats ComputeGaussianStats(const Eigen::Ref<const RowMatrix>& features,
                                   const std::string& source) {
  const Eigen::Index n = features.rows();
  if (n < 2)
    throw core::InputError(source, "features",
                           fmt::format("N too small for a covariance: need at least 2 rows, "
                                       "found {}",
                                       n));
  if (features.cols() < 1)
    throw core::InputError(source, "features", "expected at least one feature column, found 0");
  GaussianStats stats;
  stats.count = n;
  stats.mu = features.colwise().mean().transpose();
  const RowMatrix centred = features.rowwise() - stats.mu.transpose();
  stats.sigma = (centred.transpose() * centred) / static_cast<double>(n - 1);
  // GEMM rounding is not exactly symmetric; np.cov is used symmetric downstream.
  stats.sigma = 0.5 * (stats.sigma + stats.sigma.transpose()).eval();
  return stats;
}

std::string FrechetOptions::Check() const {
  if (!(eps > 0.0) || !std::isfinite(eps)) return fmt::format("eps must be > 0, found {}", eps);
  if (!(max_imaginary >= 0.0))
    return fmt::format("max_imaginary must be >= 0, found {}", max_imaginary);
  return "";
}

FrechetResult FrechetDistance(const GaussianStats& real, const GaussianStats& generated,
                              const FrechetOptions& options, const std::string& real_name,
                              const std::string& generated_name) {
  if (const std::string error = options.Check(); !error.empty()) throw core::UsageError(error);
  CheckStats(real, real_name);
  CheckStats(generated, generated_name);
  if (real.mu.size() != generated.mu.size())
    throw core::InputError(
        generated_name, "mu",
        fmt::format("feature dimension mismatch: {} has {}, {} has {}", real_name, real.mu.size(),
                    generated_name, generated.mu.size()));
  FrechetResult result;
  std::optional<TraceSqrt> root = TraceSqrtProduct(real.sigma, generated.sigma);
  if (!root) {
    result.eps_retry = true;
    const Eigen::MatrixXd offset =
        Eigen::MatrixXd::Identity(real.sigma.rows(), real.sigma.cols()) * options.eps;
    root = TraceSqrtProduct(real.sigma + offset, generated.sigma + offset);
    if (!root)
      throw core::InputError(
          generated_name, "sigma",
          fmt::format("tr sqrt(S1 S2) is not finite even after adding {} to both diagonals",
                      options.eps));
  }
  result.imaginary = root->min_eigenvalue < 0.0 ? std::sqrt(-root->min_eigenvalue) : 0.0;
  if (result.imaginary > options.max_imaginary)
    throw core::InputError(
        generated_name, "sigma",
        fmt::format("imaginary component {:.6g} in sqrt(S1 S2) (above {}): a covariance is not "
                    "positive semi-definite",
                    result.imaginary, options.max_imaginary));
  const Eigen::VectorXd diff = real.mu - generated.mu;
  result.mean_term = diff.squaredNorm();
  result.trace_sqrt = root->trace;
  result.fid =
      result.mean_term + real.sigma.trace() + generated.sigma.trace() - 2.0 * result.trace_sqrt;
  // Identical inputs give -1e-12 or so: rounding of a distance that is 0.
  // With both covariances semi-definite the distance is >= 0, so a negative
  // result is rounding; it is reported as 0 (raw value kept).
  result.raw_fid = result.fid;
  if (result.fid < 0.0) {
    result.fid = 0.0;
    result.clamped = true;
  }
  return result;
}

}  // namespace dsag::metrics
