#include "metrics/mmd.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <limits>

#include "core/error.h"
#include "tests/metrics/interop.h"

namespace dsag::metrics {
namespace {

using testing::RandomRows;
using testing::RunReference;
using testing::ScratchDir;
using testing::WriteRaw;

// |a - b| within an absolute floor plus a relative part.
void ExpectClose(double expected, double actual, double rel, const std::string& what) {
  EXPECT_NEAR(expected, actual, 1e-13 + rel * std::abs(expected)) << what;
}

TEST(MmdTest, BandwidthsArePowersOfTenFromMinus4To9InOrder) {
  const std::vector<double> b = MmdBandwidths();
  ASSERT_EQ(b.size(), 14u);
  EXPECT_DOUBLE_EQ(b.front(), 1e-4);
  EXPECT_DOUBLE_EQ(b[4], 1.0);
  EXPECT_DOUBLE_EQ(b.back(), 1e9);
  for (size_t i = 1; i < b.size(); ++i) EXPECT_NEAR(b[i] / b[i - 1], 10.0, 1e-12);
}

TEST(MmdTest, MatchesHandComputedThreeSampleEstimates) {
  // x = {0, 1, 2}, y = {3, 4, 6}: one frame of one value, bandwidth 10 (index 5).
  RowMatrix x(3, 1), y(3, 1);
  x << 0, 1, 2;
  y << 3, 4, 6;
  auto k = [](double d2) { return std::exp(-d2 / 10.0); };
  const double xx_off = 2 * (k(1) + k(4) + k(1));  // Pairs (0,1) (0,2) (1,2).
  const double yy_off = 2 * (k(1) + k(9) + k(4));  // Pairs (3,4) (3,6) (4,6).
  const double xy_diag = k(9) + k(9) + k(16);      // (0,3) (1,4) (2,6).
  const double xy_off = k(16) + k(36) + k(4) + k(25) + k(1) + k(4);
  const double biased = (3 + xx_off + 3 + yy_off - 2 * (xy_diag + xy_off)) / 9.0;
  const double unbiased_root = std::sqrt((xx_off + yy_off - 2 * xy_off) / 6.0);
  ASSERT_TRUE(std::isfinite(unbiased_root));

  MmdOptions options;
  const MmdCurves dsag = ComputeMmdCurves({x, 1}, {y, 1}, options);
  EXPECT_NEAR(dsag.a[5], biased, 1e-15);
  EXPECT_NEAR(dsag.s[5], biased, 1e-15);
  options.variant = MmdVariant::kSagcn;
  const MmdCurves sagcn = ComputeMmdCurves({x, 1}, {y, 1}, options);
  EXPECT_NEAR(sagcn.a[5], unbiased_root, 1e-15);
  EXPECT_NEAR(sagcn.s[5], unbiased_root, 1e-15);
}

TEST(MmdTest, NegativeUnbiasedEstimateIsNanAndSkipped) {
  // x = {0, 1, 2}, y = {1, 2, 4} at bandwidth 1 (index 4): by hand the
  // unbiased sum 2(2e^-1 + e^-4) + 2(e^-1 + e^-9 + e^-4) - 2(2 + e^-1 + e^-4 +
  // e^-9 + e^-16) is negative, so the reference's sqrt gives NaN.
  RowMatrix x(3, 1), y(3, 1);
  x << 0, 1, 2;
  y << 1, 2, 4;
  const double e1 = std::exp(-1.0), e4 = std::exp(-4.0), e9 = std::exp(-9.0), e16 = std::exp(-16.0);
  ASSERT_LT(2 * (2 * e1 + e4) + 2 * (e1 + e9 + e4) - 2 * (2 + e1 + e4 + e9 + e16), 0.0);
  MmdOptions options;
  options.variant = MmdVariant::kSagcn;
  const MmdCurves sagcn = ComputeMmdCurves({x, 1}, {y, 1}, options);
  EXPECT_TRUE(std::isnan(sagcn.a[4]));
  EXPECT_TRUE(std::isnan(sagcn.s[4]));
  double best = 0.0;
  for (double v : sagcn.s)
    if (!std::isnan(v)) best = std::max(best, v);
  EXPECT_EQ(ReduceMaxSkipNan(sagcn.s), best);
}

TEST(MmdTest, IdenticalSetsScoreZero) {
  const RowMatrix x = RandomRows(17, 4 * 6, 3);
  MmdOptions options;
  options.block_size = 8;
  const MmdResult dsag = ComputeMmd({x, 4}, {x, 4}, {}, {}, options);
  EXPECT_NEAR(dsag.mmd_a, 0.0, 1e-14);
  EXPECT_NEAR(dsag.mmd_s, 0.0, 1e-14);
  options.variant = MmdVariant::kSagcn;
  const MmdResult sagcn = ComputeMmd({x, 4}, {x, 4}, {}, {}, options);
  // The root of a rounding-level estimate; far below any real difference.
  EXPECT_LT(sagcn.mmd_a, 1e-6);
  EXPECT_LT(sagcn.mmd_s, 1e-6);
}

TEST(MmdTest, ReductionsFollowTheReferenceLoops) {
  // Running max from 0: {0, 0.2, 0.2, 0.5} -> mean 0.225.
  EXPECT_DOUBLE_EQ(ReduceRunningMaxMean({-1.0, 0.2, 0.1, 0.5}), 0.225);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_DOUBLE_EQ(ReduceMaxSkipNan({0.1, nan, 0.3, nan, 0.2}), 0.3);
  EXPECT_DOUBLE_EQ(ReduceMaxSkipNan({nan, nan}), 0.0);
}

// x and y of (n, frames, dim), dumped for the reference script.
nlohmann::json Reference(const RowMatrix& x, const RowMatrix& y, int64_t frames,
                         const std::string& variant, const std::vector<int64_t>& labels = {}) {
  ScratchDir dir;
  WriteRaw(dir.File("x.bin"), x);
  WriteRaw(dir.File("y.bin"), y);
  std::string args = "mmd --x " + dir.File("x.bin") + " --y " + dir.File("y.bin") + " --shape " +
                     std::to_string(x.rows()) + "," + std::to_string(frames) + "," +
                     std::to_string(x.cols() / frames) + " --variant " + variant;
  if (!labels.empty()) {
    WriteRaw(dir.File("labels.bin"), labels);
    args += " --labels " + dir.File("labels.bin");
  }
  return RunReference(args);
}

TEST(MmdTest, DsagMatchesNumpyReferenceLoops) {
  // 23 rows with blocks of 8: full, edge and diagonal blocks all occur.
  const int64_t n = 23, frames = 5, dim = 6;
  const RowMatrix x = RandomRows(n, frames * dim, 11, 0.3);
  const RowMatrix y = RandomRows(n, frames * dim, 12, 0.35, 0.05);
  MmdOptions options;
  options.block_size = 8;
  const MmdResult ours = ComputeMmd({x, frames}, {y, frames}, {}, {}, options);
  const nlohmann::json ref = Reference(x, y, frames, "dsag");
  for (int b = 0; b < 14; ++b) {
    ExpectClose(ref["curve_a"][b].get<double>(), ours.pooled_curves.a[b], 1e-10,
                "MMD-A bandwidth " + std::to_string(b));
    ExpectClose(ref["curve_s"][b].get<double>(), ours.pooled_curves.s[b], 1e-10,
                "MMD-S bandwidth " + std::to_string(b));
  }
  ExpectClose(ref["mmd_a"].get<double>(), ours.mmd_a, 1e-10, "mmd_a");
  ExpectClose(ref["mmd_s"].get<double>(), ours.mmd_s, 1e-10, "mmd_s");
  EXPECT_GT(ours.mmd_a, 1e-3);  // A real difference, not a degenerate zero.
}

TEST(MmdTest, SagcnMatchesNumpyReferenceIncludingNanSkipping) {
  // Two small samples of nearby distributions: the unbiased estimate is
  // negative at some bandwidths, so the reference's sqrt gives NaN there and
  // is skipped, and positive at others.
  const int64_t n = 12, frames = 3, dim = 4;
  const RowMatrix x = RandomRows(n, frames * dim, 21, 0.5);
  const RowMatrix y = RandomRows(n, frames * dim, 22, 0.5, 0.15);
  MmdOptions options;
  options.variant = MmdVariant::kSagcn;
  options.block_size = 8;
  const MmdResult ours = ComputeMmd({x, frames}, {y, frames}, {}, {}, options);
  const nlohmann::json ref = Reference(x, y, frames, "sagcn");
  int nan_count = 0;
  for (int b = 0; b < 14; ++b) {
    for (const auto& [key, curve] : {std::pair{"curve_a", &ours.pooled_curves.a},
                                     std::pair{"curve_s", &ours.pooled_curves.s}}) {
      const double value = (*curve)[b];
      const auto& expected = ref[key][b];
      // Up to 1e3 the estimate is far from 0, so the NaN pattern must agree;
      // above, its sign is at the level of rounding in both implementations.
      if (b <= 7) {
        ASSERT_EQ(expected.is_null(), std::isnan(value)) << key << " bandwidth " << b;
      }
      if (std::isnan(value)) ++nan_count;
      if (!expected.is_null() && !std::isnan(value) && b <= 7)
        ExpectClose(expected.get<double>(), value, 1e-9,
                    std::string(key) + " " + std::to_string(b));
    }
  }
  EXPECT_GT(nan_count, 0) << "the NaN-skipping path was not exercised";
  EXPECT_GT(ours.mmd_s, 0.1) << "no bandwidth gave a positive estimate";
  ExpectClose(ref["mmd_a"].get<double>(), ours.mmd_a, 1e-9, "mmd_a");
  ExpectClose(ref["mmd_s"].get<double>(), ours.mmd_s, 1e-9, "mmd_s");
}

TEST(MmdTest, SagcnPerClassMatchesNumpyReference) {
  const int64_t frames = 4, dim = 3;
  // Classes 0, 1, 2 interleaved, 5 + 4 + 6 sequences.
  const std::vector<int64_t> labels = {0, 1, 2, 0, 2, 1, 0, 2, 2, 1, 0, 2, 1, 0, 2};
  const int64_t n = static_cast<int64_t>(labels.size());
  RowMatrix x = RandomRows(n, frames * dim, 31, 0.5);
  RowMatrix y = RandomRows(n, frames * dim, 32, 0.5);
  for (int64_t i = 0; i < n; ++i) y.row(i).array() += 0.3 * static_cast<double>(labels[i]);
  MmdOptions options;
  options.variant = MmdVariant::kSagcn;
  options.block_size = 8;
  const MmdResult ours = ComputeMmd({x, frames}, {y, frames}, labels, labels, options);
  const nlohmann::json ref = Reference(x, y, frames, "sagcn", labels);
  ASSERT_TRUE(ours.per_class);
  ASSERT_EQ(ours.classes.size(), 3u);
  for (size_t c = 0; c < 3; ++c) {
    ExpectClose(ref["classes_a"][c].get<double>(), ours.classes[c].mmd_a, 1e-9, "class a");
    ExpectClose(ref["classes_s"][c].get<double>(), ours.classes[c].mmd_s, 1e-9, "class s");
  }
  ExpectClose(ref["mmd_a"].get<double>(), ours.mmd_a, 1e-9, "mmd_a");
  ExpectClose(ref["mmd_s"].get<double>(), ours.mmd_s, 1e-9, "mmd_s");
  EXPECT_EQ(ours.classes[2].n_real, 6);
}

TEST(MmdTest, DsagWithLabelsKeepsPooledScoreAndAddsClassBreakdown) {
  const int64_t frames = 2, dim = 3;
  const std::vector<int64_t> labels = {1, 0, 1, 0, 1, 1};
  const RowMatrix x = RandomRows(6, frames * dim, 41);
  const RowMatrix y = RandomRows(6, frames * dim, 42, 1.0, 0.5);
  MmdOptions options;
  const MmdResult pooled = ComputeMmd({x, frames}, {y, frames}, {}, {}, options);
  const MmdResult labelled = ComputeMmd({x, frames}, {y, frames}, labels, labels, options);
  EXPECT_EQ(pooled.mmd_a, labelled.mmd_a);
  EXPECT_EQ(pooled.mmd_s, labelled.mmd_s);
  EXPECT_FALSE(labelled.per_class);
  ASSERT_EQ(labelled.classes.size(), 2u);
  EXPECT_EQ(labelled.classes[0].n_real, 2);
  EXPECT_EQ(labelled.classes[1].n_real, 4);
  // Class 0 alone: rows 1 and 3.
  RowMatrix x0(2, frames * dim), y0(2, frames * dim);
  x0 << x.row(1), x.row(3);
  y0 << y.row(1), y.row(3);
  const MmdResult class0 = ComputeMmd({x0, frames}, {y0, frames}, {}, {}, options);
  EXPECT_DOUBLE_EQ(labelled.classes[0].mmd_a, class0.mmd_a);
}

TEST(MmdTest, SameBitsForAnyThreadCountAndCloseForAnyBlockSize) {
  const int64_t frames = 6, dim = 9;
  const RowMatrix x = RandomRows(70, frames * dim, 51);
  const RowMatrix y = RandomRows(70, frames * dim, 52, 1.1);
  MmdOptions options;
  options.block_size = 16;
  MmdCurves one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = ComputeMmdCurves({x, frames}, {y, frames}, options);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = ComputeMmdCurves({x, frames}, {y, frames}, options);
  }
  for (int b = 0; b < 14; ++b) {
    EXPECT_EQ(one.a[b], two.a[b]) << b;
    EXPECT_EQ(one.s[b], two.s[b]) << b;
  }
  options.block_size = 128;
  const MmdCurves single_block = ComputeMmdCurves({x, frames}, {y, frames}, options);
  for (int b = 0; b < 14; ++b) {
    ExpectClose(one.a[b], single_block.a[b], 1e-11, "a");
    ExpectClose(one.s[b], single_block.s[b], 1e-11, "s");
  }
}

TEST(MmdTest, ModesCanBeComputedAlone) {
  const RowMatrix x = RandomRows(9, 12, 61), y = RandomRows(9, 12, 62);
  MmdOptions both, only_a, only_s;
  only_a.compute_s = false;
  only_s.compute_a = false;
  const MmdCurves all = ComputeMmdCurves({x, 3}, {y, 3}, both);
  const MmdCurves a = ComputeMmdCurves({x, 3}, {y, 3}, only_a);
  const MmdCurves s = ComputeMmdCurves({x, 3}, {y, 3}, only_s);
  EXPECT_TRUE(a.s.empty());
  EXPECT_TRUE(s.a.empty());
  EXPECT_EQ(all.a, a.a);
  EXPECT_EQ(all.s, s.s);
}

TEST(MmdTest, RejectsUnequalNForPooledVariants) {
  const RowMatrix x = RandomRows(5, 6, 1), y = RandomRows(4, 6, 2);
  for (MmdVariant variant : {MmdVariant::kDsag, MmdVariant::kSagcn}) {
    MmdOptions options;
    options.variant = variant;
    try {
      ComputeMmd({x, 2}, {y, 2}, {}, {}, options, "a.npy", "b.npy");
      FAIL() << "expected InputError";
    } catch (const core::InputError& e) {
      EXPECT_EQ(e.source(), "b.npy");
      EXPECT_NE(std::string(e.what()).find("a.npy has 5"), std::string::npos) << e.what();
    }
  }
}

TEST(MmdTest, RejectsFrameOrJointMismatch) {
  const RowMatrix x = RandomRows(4, 12, 1), y = RandomRows(4, 12, 2);
  MmdOptions options;
  EXPECT_THROW(ComputeMmd({x, 2}, {y, 3}, {}, {}, options), core::InputError);
  const RowMatrix z = RandomRows(4, 18, 3);
  EXPECT_THROW(ComputeMmd({x, 2}, {z, 2}, {}, {}, options), core::InputError);
}

TEST(MmdTest, ClassesOnOneSideAreLeftOutAndListed) {
  const RowMatrix x = RandomRows(4, 6, 1), y = RandomRows(4, 6, 2);
  MmdOptions options;
  options.variant = MmdVariant::kSagcn;
  const MmdResult r = ComputeMmd({x, 2}, {y, 2}, {0, 0, 1, 1}, {0, 0, 2, 2}, options, "r", "g");
  ASSERT_EQ(r.classes.size(), 1u);
  EXPECT_EQ(r.classes[0].label, 0);
  ASSERT_EQ(r.one_sided.size(), 2u);
  EXPECT_EQ(r.one_sided[0].label, 1);
  EXPECT_EQ(r.one_sided[0].n_real, 2);
  EXPECT_EQ(r.one_sided[0].n_generated, 0);
  EXPECT_EQ(r.one_sided[1].label, 2);
  // The mean over classes is class 0's score alone.
  EXPECT_DOUBLE_EQ(r.mmd_s, r.classes[0].mmd_s);
  try {
    ComputeMmd({x, 2}, {y, 2}, {1, 1, 1, 1}, {0, 0, 0, 0}, options, "r", "g", "r_labels.npy",
               "g_labels.npy");
    FAIL() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no class occurs in both"), std::string::npos) << e.what();
    EXPECT_EQ(e.source(), "g_labels.npy");
  }
}

TEST(MmdTest, RejectsUnequalClassCounts) {
  const RowMatrix x = RandomRows(4, 6, 1), y = RandomRows(4, 6, 2);
  MmdOptions options;
  options.variant = MmdVariant::kSagcn;
  EXPECT_THROW(ComputeMmd({x, 2}, {y, 2}, {0, 0, 1, 1}, {0, 0, 0, 1}, options), core::InputError);
  // A singleton class leaves the unbiased estimate undefined (0 / 0).
  EXPECT_THROW(ComputeMmd({x, 2}, {y, 2}, {0, 0, 0, 1}, {0, 0, 0, 1}, options), core::InputError);
  EXPECT_THROW(ComputeMmd({x, 2}, {y, 2}, {0, -1, 0, 1}, {0, 0, 0, 1}, options), core::InputError);
}

TEST(MmdTest, SagcnCapsEachClassAtMaxPerClass) {
  const RowMatrix x = RandomRows(7, 4, 71), y = RandomRows(5, 4, 72);
  MmdOptions options;
  options.variant = MmdVariant::kSagcn;
  options.max_per_class = 3;
  // 7 real and 5 generated of class 0: both capped to their first 3.
  const MmdResult capped =
      ComputeMmd({x, 2}, {y, 2}, std::vector<int64_t>(7, 0), std::vector<int64_t>(5, 0), options);
  const MmdResult direct = ComputeMmd({x.topRows(3), 2}, {y.topRows(3), 2}, {}, {}, options);
  ASSERT_EQ(capped.classes.size(), 1u);
  EXPECT_EQ(capped.classes[0].n_real, 3);
  EXPECT_DOUBLE_EQ(capped.mmd_a, direct.mmd_a);
  EXPECT_DOUBLE_EQ(capped.mmd_s, direct.mmd_s);
}

TEST(MmdTest, OptionsCheckNamesTheProblem) {
  MmdOptions options;
  EXPECT_EQ(options.Check(), "");
  options.block_size = 2;
  EXPECT_NE(options.Check().find("block_size"), std::string::npos);
  options = MmdOptions();
  options.compute_a = options.compute_s = false;
  EXPECT_NE(options.Check(), "");
  EXPECT_THROW(ParseMmdVariant("mugl"), core::UsageError);
  EXPECT_EQ(ParseMmdVariant("sagcn"), MmdVariant::kSagcn);
}

}  // namespace
}  // namespace dsag::metrics
