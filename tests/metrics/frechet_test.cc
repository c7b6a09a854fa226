#include "metrics/frechet.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "tests/metrics/interop.h"

namespace dsag::metrics {
namespace {

using testing::RandomRows;
using testing::RunReference;
using testing::ScratchDir;
using testing::WriteRaw;

nlohmann::json Reference(const RowMatrix& x, const RowMatrix& y) {
  ScratchDir dir;
  WriteRaw(dir.File("x.bin"), x);
  WriteRaw(dir.File("y.bin"), y);
  return RunReference("fid --x " + dir.File("x.bin") + " --y " + dir.File("y.bin") + " --shape " +
                      std::to_string(x.rows()) + "," + std::to_string(x.cols()) + " --shape-y " +
                      std::to_string(y.rows()) + "," + std::to_string(y.cols()));
}

// Rows with correlated columns, so the covariance is far from diagonal.
RowMatrix Correlated(int64_t n, int64_t d, uint32_t seed, double shift) {
  const RowMatrix z = RandomRows(n, d, seed);
  const RowMatrix mix = RandomRows(d, d, seed + 1000, 0.5);
  RowMatrix out = z * mix;
  out.array() += shift;
  return out;
}

TEST(FrechetTest, CovarianceIsNumpysWithDdofOne) {
  RowMatrix x(2, 2);
  x << 1, 2, 3, 6;
  const GaussianStats stats = ComputeGaussianStats(x, "x");
  EXPECT_DOUBLE_EQ(stats.mu[0], 2.0);
  EXPECT_DOUBLE_EQ(stats.mu[1], 4.0);
  // (x1 - x2)(x1 - x2)^T / (2 - 1) = [2 4]^T [2 4] / 2.
  EXPECT_DOUBLE_EQ(stats.sigma(0, 0), 2.0);
  EXPECT_DOUBLE_EQ(stats.sigma(0, 1), 4.0);
  EXPECT_DOUBLE_EQ(stats.sigma(1, 1), 8.0);
  EXPECT_EQ(stats.count, 2);
}

TEST(FrechetTest, ShiftedCopyScoresSquaredShift) {
  const RowMatrix x = Correlated(60, 7, 1, 0.0);
  RowMatrix y = x;
  Eigen::RowVectorXd shift(7);
  shift << 0.5, -1.0, 0.25, 2.0, 0.0, -0.75, 1.5;
  y.rowwise() += shift;
  const FrechetResult result =
      FrechetDistance(ComputeGaussianStats(x, "x"), ComputeGaussianStats(y, "y"), {});
  EXPECT_NEAR(result.fid, shift.squaredNorm(), 1e-9);
  EXPECT_FALSE(result.eps_retry);
}

TEST(FrechetTest, RankDeficientShiftedCopyScoresSquaredShift) {
  // 5 rows in 12 dimensions: both covariances have rank 4.
  const RowMatrix x = Correlated(5, 12, 2, 0.0);
  RowMatrix y = x;
  y.array() += 0.3;
  const GaussianStats sx = ComputeGaussianStats(x, "x");
  const GaussianStats sy = ComputeGaussianStats(y, "y");
  const FrechetResult result = FrechetDistance(sx, sy, {});
  EXPECT_NEAR(result.fid, 12 * 0.09, 1e-9);
  EXPECT_LT(result.imaginary, 1e-6);
}

TEST(FrechetTest, MatchesPytorchFidOnFullRankSets) {
  const RowMatrix x = Correlated(300, 16, 3, 0.0);
  const RowMatrix y = Correlated(250, 16, 4, 0.2);
  const FrechetResult ours =
      FrechetDistance(ComputeGaussianStats(x, "x"), ComputeGaussianStats(y, "y"), {});
  const nlohmann::json ref = Reference(x, y);
  ASSERT_FALSE(ref["sqrtm_retry"].get<bool>());
  const double expected = ref["fid_sqrtm"].get<double>();
  EXPECT_GT(expected, 1.0);
  EXPECT_NEAR(ours.fid, expected, 1e-9 * expected);
  EXPECT_NEAR(ours.fid, ref["fid_eigvals"].get<double>(), 1e-9 * expected);
}

TEST(FrechetTest, MatchesIndependentSpectrumOnRankDeficientSets) {
  // N < D on both sides: rank-deficient covariances and a singular product.
  const RowMatrix x = Correlated(9, 20, 5, 0.0);
  const RowMatrix y = Correlated(11, 20, 6, 0.1);
  const FrechetResult ours =
      FrechetDistance(ComputeGaussianStats(x, "x"), ComputeGaussianStats(y, "y"), {});
  const nlohmann::json ref = Reference(x, y);
  const double expected = ref["fid_eigvals"].get<double>();
  EXPECT_NEAR(ours.fid, expected, 1e-7 * expected);
  // scipy's sqrtm on the singular product agrees to its own accuracy.
  EXPECT_NEAR(ours.fid, ref["fid_sqrtm"].get<double>(), 1e-4 * expected);
}

TEST(FrechetTest, RejectsTooFewRowsForACovariance) {
  const RowMatrix one = RandomRows(1, 4, 7);
  try {
    ComputeGaussianStats(one, "gen.npy");
    FAIL() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.source(), "gen.npy");
    EXPECT_NE(std::string(e.what()).find("N too small"), std::string::npos) << e.what();
  }
}

TEST(FrechetTest, RejectsDimensionMismatch) {
  const GaussianStats a = ComputeGaussianStats(RandomRows(10, 4, 1), "a");
  const GaussianStats b = ComputeGaussianStats(RandomRows(10, 5, 2), "b");
  EXPECT_THROW(FrechetDistance(a, b, {}), core::InputError);
}

TEST(FrechetTest, CovarianceThatIsNotSemiDefiniteIsRefused) {
  // Saved statistics with a negative variance: pytorch-fid raises on the
  // complex sqrt(S1 S2); the formula alone would give a wrong, even negative,
  // distance (-29.77 for S = -5 I before this check).
  GaussianStats a, b;
  a.mu = Eigen::VectorXd::Zero(2);
  b.mu = Eigen::VectorXd::Zero(2);
  a.sigma = Eigen::MatrixXd::Identity(2, 2);
  b.sigma = Eigen::MatrixXd::Identity(2, 2);
  b.sigma(1, 1) = -1.0;
  try {
    FrechetDistance(a, b, {}, "real.npz", "gen.npz");
    FAIL() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("gen.npz: sigma: expected a positive semi-definite "
                                         "covariance, found eigenvalue -1"),
              std::string::npos)
        << e.what();
  }
  b.sigma = -5.0 * Eigen::MatrixXd::Identity(2, 2);
  b.mu = Eigen::VectorXd::Ones(2);
  EXPECT_THROW(FrechetDistance(a, b, {}, "real.npz", "gen.npz"), core::InputError);
  // Rounding of float32 statistics passes: asymmetry 1e-7 relative, an
  // eigenvalue of -1e-8 against a largest of 1.
  b.sigma = Eigen::MatrixXd::Identity(2, 2);
  b.sigma(0, 1) = 1e-7;
  b.sigma(1, 1) = -1e-8;
  EXPECT_NO_THROW(FrechetDistance(a, b, {}, "real.npz", "gen.npz"));
}

TEST(FrechetTest, RejectsAsymmetricOrNonFiniteSigma) {
  GaussianStats a, b;
  a.mu = b.mu = Eigen::VectorXd::Zero(2);
  a.sigma = Eigen::MatrixXd::Identity(2, 2);
  b.sigma = Eigen::MatrixXd::Identity(2, 2);
  b.sigma(0, 1) = 0.5;
  EXPECT_THROW(FrechetDistance(a, b, {}), core::InputError);
  b.sigma(0, 1) = std::nan("");
  EXPECT_THROW(FrechetDistance(a, b, {}), core::InputError);
}

TEST(FrechetTest, OverflowingProductFailsAfterTheEpsRetry) {
  GaussianStats a, b;
  a.mu = b.mu = Eigen::VectorXd::Zero(3);
  a.sigma = Eigen::MatrixXd::Identity(3, 3) * 1e200;
  b.sigma = Eigen::MatrixXd::Identity(3, 3) * 1e200;
  try {
    FrechetDistance(a, b, {});
    FAIL() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("even after adding"), std::string::npos) << e.what();
  }
}

TEST(FrechetTest, OptionsCheckRejectsNonPositiveEps) {
  FrechetOptions options;
  EXPECT_EQ(options.Check(), "");
  options.eps = 0.0;
  EXPECT_NE(options.Check(), "");
}

}  // namespace
}  // namespace dsag::metrics
