// Maximum mean discrepancy between a real and a generated set of sequences,
// in the two published variants (PROTOCOL.md §5, docs/METRICS.md).
//
// Kernel k(x, y) = exp(-|x - y|^2 / b) for the bandwidths b = 10^-4 .. 10^9.
// MMD-A averages over frames the estimate on per-frame vectors; MMD-S is the
// estimate on whole flattened sequences (frame-major). Squared distances are
// computed once per pair of rows with a blocked GEMM (|x|^2 + |y|^2 - 2 x.y on
// centred data, clamped at 0) and reused for every bandwidth and both modes:
// the whole-sequence distance is the sum over frames of the per-frame ones.
// Work is split over a fixed grid of row blocks run with oneTBB; partial sums
// are reduced in grid order, so the result does not depend on the thread count.
// Workspace is a few block x block matrices per thread, never N x N x D.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace dsag::metrics {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

enum class MmdVariant {
  // skelemoa/dsag metrics/mmd.py (also MUGL): biased MMD^2 over all N x N
  // entries, classes pooled, mean over bandwidths of the running maximum.
  kDsag,
  // SA-GCN util/evaluation.py (copied into Kinetic-GAN): per class, root of
  // the unbiased estimate, maximum over bandwidths skipping NaN, mean over classes.
  kSagcn,
};

// "dsag" / "sagcn".
const char* MmdVariantName(MmdVariant variant);
// Throws core::UsageError for anything but "dsag" or "sagcn".
MmdVariant ParseMmdVariant(const std::string& name);

// 10^j for j = -4 .. 9, in that order (the order matters for the running maximum).
std::vector<double> MmdBandwidths();

struct MmdOptions {
  MmdVariant variant = MmdVariant::kDsag;
  bool compute_a = true;  // MMD-A (frame-averaged).
  bool compute_s = true;  // MMD-S (whole sequences).
  // Rows per GEMM block. Workspace per thread is about 4 * block_size^2 doubles
  // plus two block_size x D slices.
  int block_size = 128;
  // sagcn only: the first this-many sequences of each class are used, as the
  // reference does (it bounds the reference's memory).
  int max_per_class = 2000;

  // "" when valid, else the reason.
  std::string Check() const;
};

// One set of N sequences of T frames of D values, row n = sequence n laid out
// frame-major (T blocks of D), as (N, T, D) in C order.
struct SequenceView {
  Eigen::Ref<const RowMatrix> rows;
  int64_t frames = 0;
};

// The estimate per bandwidth (MmdBandwidths() order) before the variant's
// reduction: for dsag the biased MMD^2, for sagcn the root of the unbiased
// MMD^2 (NaN where the unbiased estimate is negative). MMD-A values are the
// frame average sum_t estimate_t / T accumulated in frame order.
struct MmdCurves {
  std::vector<double> a;  // Empty when MMD-A was not requested.
  std::vector<double> s;  // Empty when MMD-S was not requested.
};

// Both sets must have the same number of rows (both published estimators pair
// the i-th rows), the same T and D, and at least 1 row (dsag) or 2 (sagcn).
// Throws core::UsageError on shape mismatch; values are not checked here.
MmdCurves ComputeMmdCurves(const SequenceView& x, const SequenceView& y, const MmdOptions& options);

// dsag: running maximum from 0 over the bandwidths in order, then its mean.
double ReduceRunningMaxMean(const std::vector<double>& curve);
// sagcn: maximum over bandwidths, starting from 0 and skipping NaN.
double ReduceMaxSkipNan(const std::vector<double>& curve);

// One class's scores (per-class evaluation).
struct ClassMmd {
  int64_t label = 0;
  int64_t n_real = 0;  // Rows used (after max_per_class for sagcn).
  int64_t n_generated = 0;
  double mmd_a = 0.0;
  double mmd_s = 0.0;
};

struct MmdResult {
  MmdVariant variant = MmdVariant::kDsag;
  double mmd_a = 0.0;  // Meaningful when options.compute_a.
  double mmd_s = 0.0;  // Meaningful when options.compute_s.
  int64_t n_real = 0;
  int64_t n_generated = 0;
  int64_t frames = 0;
  int64_t dim = 0;                // Values per frame.
  bool per_class = false;         // true: mmd_a / mmd_s are means over classes.
  std::vector<ClassMmd> classes;  // Filled when labels were given, in label order.
  // Classes present on one side only (label, real count, generated count):
  // left out of `classes` and of sagcn's mean over classes.
  struct OneSided {
    int64_t label = 0;
    int64_t n_real = 0;
    int64_t n_generated = 0;
  };
  std::vector<OneSided> one_sided;
  MmdCurves pooled_curves;        // dsag pooled run: per-bandwidth estimates.
};

// The variant's score. `real` and `generated` hold (N, T*D) rows; labels are
// optional (empty = no labels; both or neither). With labels, sagcn scores each
// class (first max_per_class of each, in order) and averages; dsag scores the
// pooled sets as its reference does and adds a per-class breakdown. Classes are
// the labels that occur on both sides; a class present on one side only is
// left out and listed in one_sided (an InputError when no class is on both);
// per-class counts that differ are a core::InputError naming the class; `real_name` and
// `generated_name` name the sources in messages.
MmdResult ComputeMmd(const SequenceView& real, const SequenceView& generated,
                     const std::vector<int64_t>& real_labels,
                     const std::vector<int64_t>& generated_labels, const MmdOptions& options,
                     const std::string& real_name = "real",
                     const std::string& generated_name = "generated",
                     const std::string& real_labels_name = "",
                     const std::string& generated_labels_name = "");

}  // namespace dsag::metrics
