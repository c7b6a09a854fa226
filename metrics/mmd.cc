#include "metrics/mmd.h"

#include <cblas.h>
#include <fmt/core.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>

#include "core/blas_threads.h"
#include "core/error.h"
#include "metrics/exp_sum.h"

namespace dsag::metrics {
namespace {

constexpr int kNumBandwidths = 14;
// Pairs whose GEMM distance is below this fraction of |x|^2 + |y|^2 are
// recomputed as |x - y|^2, keeping every distance to about 1e-13 relative.
constexpr double kRecomputeBelow = 1e-3;
using Index = Eigen::Index;
using NegInverse = std::array<double, kNumBandwidths>;

// Which entries of a distance block enter the kernel sums.
enum class Region {
  kFull,         // Every entry.
  kStrictUpper,  // c > r: a symmetric block on the diagonal, each unordered pair once.
  kOffDiagonal,  // c != r: the unbiased estimator drops the paired x_i, y_i terms.
};

enum class Pair { kXX, kYY, kXY };

struct BlockTask {
  Pair pair = Pair::kXX;
  Index i0 = 0, ni = 0;  // Rows of the first set.
  Index j0 = 0, nj = 0;  // Rows of the second set.
  Region region = Region::kFull;
  bool symmetric = false;  // Same rows on both sides (i0 == j0 of XX or YY).
};

// exp(-x) is 0 in double precision beyond this x.
constexpr double kUnderflow = 745.2;
// Below this x, exp(-x) - 1 is summed as its Taylor series from power sums:
// with kTaylorTerms terms the truncation is below 1e-16 of the leading term.
constexpr double kTaylorBelow = 0.05;
constexpr int kTaylorTerms = 8;

// Per bandwidth b, three accumulators of a region's kernel values: at
// [b] the sum of exp(-d / b) computed directly, at [kNumBandwidths + b] the
// sum of exp(-d / b) - 1 where it came from the Taylor series, and at
// [2 * kNumBandwidths + b] how many entries took that series. Keeping the
// series part minus 1 preserves the tiny large-bandwidth differences, and
// keeping direct values whole preserves the tiny small-bandwidth ones; the
// counts enter the estimate as exact integers.
constexpr int kSlots = 3 * kNumBandwidths;

void AddSegment(const double* d, Index count, const NegInverse& neg_inverse, double* sums) {
  if (count <= 0) return;
  const Eigen::Map<const Eigen::ArrayXd> segment(d, count);
  const double d_min = segment.minCoeff();
  const double d_max = segment.maxCoeff();
  std::array<double, kTaylorTerms + 1> power_sums;  // [k] = sum d^k / k!.
  bool have_power_sums = false;
  for (int b = 0; b < kNumBandwidths; ++b) {
    const double c = neg_inverse[b];        // -1 / bandwidth.
    if (-c * d_min > kUnderflow) continue;  // Every kernel value is 0.
    if (-c * d_max <= kTaylorBelow) {
      if (!have_power_sums) {
        Eigen::ArrayXd power = segment;
        double factorial = 1.0;
        for (int k = 1; k <= kTaylorTerms; ++k) {
          factorial *= k;
          power_sums[k] = power.sum() / factorial;
          power *= segment;
        }
        have_power_sums = true;
      }
      double acc = power_sums[kTaylorTerms];
      for (int k = kTaylorTerms - 1; k >= 1; --k) acc = power_sums[k] + c * acc;
      sums[kNumBandwidths + b] += c * acc;
      sums[2 * kNumBandwidths + b] += static_cast<double>(count);
    } else {
      sums[b] += SumScaledExp(d, count, c);
    }
  }
}

// AddSegment over the entries of `region` in a distance block, row by row:
// rows are short enough to stay in L1 while the 14 bandwidths reuse them.
void AddKernelSums(const RowMatrix& d, Region region, const NegInverse& neg_inverse, double* sums) {
  const Index cols = d.cols();
  for (Index r = 0; r < d.rows(); ++r) {
    const double* row = d.data() + r * cols;
    switch (region) {
      case Region::kFull:
        AddSegment(row, cols, neg_inverse, sums);
        break;
      case Region::kStrictUpper:
        AddSegment(row + r + 1, cols - r - 1, neg_inverse, sums);
        break;
      case Region::kOffDiagonal:
        AddSegment(row, std::min(r, cols), neg_inverse, sums);
        AddSegment(row + r + 1, cols - r - 1, neg_inverse, sums);
        break;
    }
  }
}

std::vector<BlockTask> MakeTasks(Index n, Index block, bool drop_paired_diagonal) {
  std::vector<BlockTask> tasks;
  const Index blocks = (n + block - 1) / block;
  auto rows = [&](Index b) { return std::min(block, n - b * block); };
  for (Pair pair : {Pair::kXX, Pair::kYY}) {
    for (Index bi = 0; bi < blocks; ++bi) {
      for (Index bj = bi; bj < blocks; ++bj) {
        BlockTask task;
        task.pair = pair;
        task.i0 = bi * block;
        task.ni = rows(bi);
        task.j0 = bj * block;
        task.nj = rows(bj);
        task.symmetric = bi == bj;
        task.region = task.symmetric ? Region::kStrictUpper : Region::kFull;
        tasks.push_back(task);
      }
    }
  }
  for (Index bi = 0; bi < blocks; ++bi) {
    for (Index bj = 0; bj < blocks; ++bj) {
      BlockTask task;
      task.pair = Pair::kXY;
      task.i0 = bi * block;
      task.ni = rows(bi);
      task.j0 = bj * block;
      task.nj = rows(bj);
      task.region = (bi == bj && drop_paired_diagonal) ? Region::kOffDiagonal : Region::kFull;
      tasks.push_back(task);
    }
  }
  return tasks;
}

// Kernel sums of one block over every frame (MMD-A) and over whole sequences
// (MMD-S, from the accumulated per-frame distances).
void RunTask(const BlockTask& task, const SequenceView& x, const SequenceView& y,
             const Eigen::RowVectorXd& mean, Index dim, const NegInverse& neg_inverse,
             bool compute_a, bool compute_s, double* a_sums, double* s_sums) {
  const auto& first = task.pair == Pair::kYY ? y.rows : x.rows;
  const auto& second = task.pair == Pair::kXX ? x.rows : y.rows;
  const Index frames = x.frames;
  RowMatrix xi(task.ni, dim), yj(task.nj, dim), g(task.ni, task.nj), dt(task.ni, task.nj);
  RowMatrix ds;
  if (compute_s) ds = RowMatrix::Zero(task.ni, task.nj);
  Eigen::VectorXd norm_i(task.ni), norm_j(task.nj);
  for (Index t = 0; t < frames; ++t) {
    const auto frame_mean = mean.segment(t * dim, dim);
    // Centring keeps |x|^2 small relative to the distances, limiting the
    // cancellation of the GEMM route.
    xi = first.block(task.i0, t * dim, task.ni, dim).rowwise() - frame_mean;
    norm_i = xi.rowwise().squaredNorm();
    if (task.symmetric) {
      norm_j = norm_i;
    } else {
      yj = second.block(task.j0, t * dim, task.nj, dim).rowwise() - frame_mean;
      norm_j = yj.rowwise().squaredNorm();
    }
    const RowMatrix& right = task.symmetric ? xi : yj;
    // g = xi * right^T. OpenBLAS's kernels are several times faster than
    // Eigen's SSE2 baseline for these shapes (bench/mmd_bench.cc).
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, static_cast<int>(task.ni),
                static_cast<int>(task.nj), static_cast<int>(dim), 1.0, xi.data(),
                static_cast<int>(dim), right.data(), static_cast<int>(dim), 0.0, g.data(),
                static_cast<int>(task.nj));
    for (Index r = 0; r < task.ni; ++r) {
      const double* g_row = g.data() + r * task.nj;
      double* row = dt.data() + r * task.nj;
      for (Index c = 0; c < task.nj; ++c) {
        const double norms = norm_i[r] + norm_j[c];
        row[c] = norms - 2.0 * g_row[c];
        // The GEMM route loses digits for near-duplicate pairs (its error is
        // about eps * (|x|^2 + |y|^2)); those few, and any value below 0, are
        // recomputed directly.
        if (row[c] < kRecomputeBelow * norms) row[c] = (xi.row(r) - right.row(c)).squaredNorm();
      }
    }
    // A point's distance to itself is exactly 0, as in the reference's broadcast.
    if (task.symmetric) dt.diagonal().setZero();
    if (compute_a) AddKernelSums(dt, task.region, neg_inverse, a_sums + t * kSlots);
    if (compute_s) ds += dt;
  }
  if (compute_s) AddKernelSums(ds, task.region, neg_inverse, s_sums);
}

// `numerator` is sum(Kxx + Kyy - 2 Kxy) over the entries the variant keeps:
// all m x m for dsag, off-diagonal ones for sagcn.
double Estimate(MmdVariant variant, Index m, double numerator) {
  const double md = static_cast<double>(m);
  // dsag: mean(Kxx + Kyy - 2 Kxy) over m x m entries.
  if (variant == MmdVariant::kDsag) return numerator / (md * md);
  // sqrt of the unbiased estimate; negative gives NaN, which the reduction skips.
  return std::sqrt(numerator / (md * (md - 1.0)));
}

double Mean(const std::vector<double>& values) {
  double sum = 0.0;
  for (double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}

std::map<int64_t, std::vector<Index>> GroupByLabel(const std::vector<int64_t>& labels,
                                                   const std::string& name) {
  std::map<int64_t, std::vector<Index>> groups;
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] < 0)
      throw core::InputError(name, "labels",
                             fmt::format("label {} at index {}: expected >= 0", labels[i], i));
    groups[labels[i]].push_back(static_cast<Index>(i));
  }
  return groups;
}

RowMatrix GatherRows(const Eigen::Ref<const RowMatrix>& rows, const std::vector<Index>& index,
                     size_t count) {
  RowMatrix out(static_cast<Index>(count), rows.cols());
  for (size_t k = 0; k < count; ++k) out.row(static_cast<Index>(k)) = rows.row(index[k]);
  return out;
}

void Reduce(MmdVariant variant, const MmdCurves& curves, double* mmd_a, double* mmd_s) {
  auto reduce = variant == MmdVariant::kDsag ? ReduceRunningMaxMean : ReduceMaxSkipNan;
  if (!curves.a.empty()) *mmd_a = reduce(curves.a);
  if (!curves.s.empty()) *mmd_s = reduce(curves.s);
}

}  // namespace

const char* MmdVariantName(MmdVariant variant) {
  return variant == MmdVariant::kDsag ? "dsag" : "sagcn";
}

MmdVariant ParseMmdVariant(const std::string& name) {
  if (name == "dsag") return MmdVariant::kDsag;
  if (name == "sagcn") return MmdVariant::kSagcn;
  throw core::UsageError(fmt::format("unknown MMD variant '{}': expected dsag or sagcn", name));
}

std::vector<double> MmdBandwidths() {
  // Written as the reference's 10 ** j so that 10^-4 etc. are the same doubles.
  std::vector<double> out;
  for (int j = -4; j < 10; ++j) out.push_back(j < 0 ? 1.0 / std::pow(10.0, -j) : std::pow(10.0, j));
  return out;
}

std::string MmdOptions::Check() const {
  if (!compute_a && !compute_s) return "nothing to compute: enable MMD-A or MMD-S";
  if (block_size < 8 || block_size > 4096)
    return fmt::format("block_size must be in [8, 4096], found {}", block_size);
  if (max_per_class < 2) return fmt::format("max_per_class must be >= 2, found {}", max_per_class);
  return "";
}

MmdCurves ComputeMmdCurves(const SequenceView& x, const SequenceView& y,
                           const MmdOptions& options) {
  if (const std::string error = options.Check(); !error.empty()) throw core::UsageError(error);
  const Index m = x.rows.rows();
  if (y.rows.rows() != m || x.frames != y.frames || x.rows.cols() != y.rows.cols())
    throw core::UsageError(
        fmt::format("MMD needs two sets of the same shape, found {}x{} (T={}) and {}x{} (T={})", m,
                    x.rows.cols(), x.frames, y.rows.rows(), y.rows.cols(), y.frames));
  const Index min_rows = options.variant == MmdVariant::kDsag ? 1 : 2;
  if (m < min_rows)
    throw core::UsageError(fmt::format("variant {} needs at least {} sequences per set, found {}",
                                       MmdVariantName(options.variant), min_rows, m));
  if (x.frames < 1 || x.rows.cols() % x.frames != 0 || x.rows.cols() == 0)
    throw core::UsageError(
        fmt::format("row length {} is not a positive multiple of T={}", x.rows.cols(), x.frames));
  const Index frames = x.frames;
  const Index dim = x.rows.cols() / frames;
  // A whole-sequence squared distance is at most T * D * (2 max|v|)^2; past
  // double's range it would be inf and every kernel value a wrong 0.
  {
    const double largest = std::max(x.rows.cwiseAbs().maxCoeff(), y.rows.cwiseAbs().maxCoeff());
    const double bound = static_cast<double>(x.rows.cols()) * 4.0 * largest * largest;
    if (!(bound < 1e300))
      throw core::InputError(
          "MMD input", "values",
          fmt::format("the largest |value| is {:.3g}: squared distances over {} values would "
                      "overflow double precision (keep |value| below {:.3g}; rescale the data, "
                      "e.g. to metres)",
                      largest, x.rows.cols(),
                      std::sqrt(1e300 / (4.0 * static_cast<double>(x.rows.cols())))));
  }

  NegInverse neg_inverse;
  const std::vector<double> bandwidths = MmdBandwidths();
  for (int b = 0; b < kNumBandwidths; ++b) neg_inverse[b] = -1.0 / bandwidths[b];

  const Eigen::RowVectorXd mean =
      (x.rows.colwise().sum() + y.rows.colwise().sum()) / static_cast<double>(2 * m);
  const bool drop_paired = options.variant == MmdVariant::kSagcn;
  const std::vector<BlockTask> tasks = MakeTasks(m, options.block_size, drop_paired);

  // One slot per task, reduced below in task order: deterministic for any thread count.
  const size_t a_stride = options.compute_a ? static_cast<size_t>(frames) * kSlots : 0;
  std::vector<double> a_sums(tasks.size() * a_stride, 0.0);
  std::vector<double> s_sums(tasks.size() * kSlots, 0.0);
  const core::SingleThreadedBlas blas_threads;
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, tasks.size(), 1), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t k = range.begin(); k != range.end(); ++k)
          RunTask(tasks[k], x, y, mean, dim, neg_inverse, options.compute_a, options.compute_s,
                  a_sums.data() + k * a_stride, s_sums.data() + k * kSlots);
      });

  // Totals over blocks of one frame's (or the sequences') sums, then the estimate.
  auto estimates = [&](const std::vector<double>& sums, size_t stride, size_t offset) {
    std::array<double, kNumBandwidths> out;
    for (int b = 0; b < kNumBandwidths; ++b) {
      // Weighted xx + yy - 2 xy of each accumulator; xx and yy blocks stand
      // for (i, j) and (j, i), hence weight 2 as for xy.
      std::array<double, 3> total = {0.0, 0.0, 0.0};
      for (size_t k = 0; k < tasks.size(); ++k) {
        const double weight = tasks[k].pair == Pair::kXY ? -2.0 : 2.0;
        for (int slot = 0; slot < 3; ++slot)
          total[slot] += weight * sums[k * stride + offset + slot * kNumBandwidths + b];
      }
      // Diagonal kernel values of xx and yy are 1 (dsag keeps them).
      const double diagonal = options.variant == MmdVariant::kDsag ? 2.0 * m : 0.0;
      // Exact: integer counts and the diagonal cancel with the -1 of the series part.
      const double constants = total[2] + diagonal;
      out[b] = Estimate(options.variant, m, total[0] + total[1] + constants);
    }
    return out;
  };

  MmdCurves curves;
  if (options.compute_a) {
    curves.a.assign(kNumBandwidths, 0.0);
    for (Index t = 0; t < frames; ++t) {
      const auto frame = estimates(a_sums, a_stride, static_cast<size_t>(t) * kSlots);
      // The reference adds estimate / T frame by frame.
      for (int b = 0; b < kNumBandwidths; ++b)
        curves.a[b] += frame[b] / static_cast<double>(frames);
    }
  }
  if (options.compute_s) {
    const auto whole = estimates(s_sums, kSlots, 0);
    curves.s.assign(whole.begin(), whole.end());
  }
  return curves;
}

double ReduceRunningMaxMean(const std::vector<double>& curve) {
  double running = 0.0;
  double sum = 0.0;
  for (double v : curve) {
    if (v > running) running = v;
    sum += running;
  }
  return curve.empty() ? 0.0 : sum / static_cast<double>(curve.size());
}

double ReduceMaxSkipNan(const std::vector<double>& curve) {
  double best = 0.0;
  for (double v : curve)
    if (v > best) best = v;  // NaN compares false: skipped, as in the reference.
  return best;
}

MmdResult ComputeMmd(const SequenceView& real, const SequenceView& generated,
                     const std::vector<int64_t>& real_labels,
                     const std::vector<int64_t>& generated_labels, const MmdOptions& options,
                     const std::string& real_name, const std::string& generated_name,
                     const std::string& real_labels_name,
                     const std::string& generated_labels_name) {
  if (const std::string error = options.Check(); !error.empty()) throw core::UsageError(error);
  // Label errors name the labels' files where they have their own.
  const std::string& rl = real_labels_name.empty() ? real_name : real_labels_name;
  const std::string& gl = generated_labels_name.empty() ? generated_name : generated_labels_name;
  MmdResult result;
  result.variant = options.variant;
  result.n_real = real.rows.rows();
  result.n_generated = generated.rows.rows();
  result.frames = real.frames;
  result.dim = real.frames > 0 ? real.rows.cols() / real.frames : 0;
  if (real.frames != generated.frames)
    throw core::InputError(generated_name, "shape",
                           fmt::format("T mismatch: {} has T={}, {} has T={}", real_name,
                                       real.frames, generated_name, generated.frames));
  if (real.rows.cols() != generated.rows.cols())
    throw core::InputError(
        generated_name, "shape",
        fmt::format("values per frame mismatch (J or P differ): {} has {}, {} has {}", real_name,
                    result.dim, generated_name, generated.rows.cols() / generated.frames));
  if (real_labels.empty() != generated_labels.empty())
    throw core::UsageError("labels must be given for both sets or for neither");
  if (!real_labels.empty() && static_cast<Index>(real_labels.size()) != real.rows.rows())
    throw core::InputError(
        rl, "labels",
        fmt::format("expected {} labels, found {}", real.rows.rows(), real_labels.size()));
  if (!generated_labels.empty() &&
      static_cast<Index>(generated_labels.size()) != generated.rows.rows())
    throw core::InputError(gl, "labels",
                           fmt::format("expected {} labels, found {}", generated.rows.rows(),
                                       generated_labels.size()));

  const char* variant = MmdVariantName(options.variant);
  const bool sagcn = options.variant == MmdVariant::kSagcn;
  const Index min_rows = sagcn ? 2 : 1;
  const bool pooled = !sagcn || real_labels.empty();
  if (pooled) {
    if (result.n_real != result.n_generated)
      throw core::InputError(
          generated_name, "N",
          fmt::format("variant {} pairs the sets row by row and needs equal N: {} has {}, {} has "
                      "{} (compare only at equal N; `dsag metrics score` draws equal counts per class)",
                      variant, real_name, result.n_real, generated_name, result.n_generated));
    if (result.n_real < min_rows)
      throw core::InputError(real_name, "N",
                             fmt::format("variant {} needs at least {} sequences, found {}",
                                         variant, min_rows, result.n_real));
    result.pooled_curves = ComputeMmdCurves(real, generated, options);
    Reduce(options.variant, result.pooled_curves, &result.mmd_a, &result.mmd_s);
  }
  if (real_labels.empty()) return result;

  const auto real_groups = GroupByLabel(real_labels, rl);
  const auto generated_groups = GroupByLabel(generated_labels, gl);
  std::map<int64_t, std::pair<size_t, size_t>> counts;
  for (const auto& [label, rows] : real_groups) counts[label].first = rows.size();
  for (const auto& [label, rows] : generated_groups) counts[label].second = rows.size();
  // A class present on one side only has no pair to compare: it is left out
  // of the breakdown (and of sagcn's mean) and listed.
  for (auto it = counts.begin(); it != counts.end();) {
    if (it->second.first == 0 || it->second.second == 0) {
      result.one_sided.push_back({it->first, static_cast<int64_t>(it->second.first),
                                  static_cast<int64_t>(it->second.second)});
      it = counts.erase(it);
    } else {
      ++it;
    }
  }
  if (counts.empty())
    throw core::InputError(gl, "labels",
                           fmt::format("no class occurs in both {} and {}: nothing to compare",
                                       rl, gl));
  for (const auto& [label, count] : counts) {
    size_t n_real = count.first, n_generated = count.second;
    if (sagcn) {
      n_real = std::min<size_t>(n_real, options.max_per_class);
      n_generated = std::min<size_t>(n_generated, options.max_per_class);
    }
    if (n_real != n_generated)
      throw core::InputError(
          gl, "labels",
          fmt::format("variant {} pairs the i-th real and generated sequence of each class: class "
                      "{} has {} real and {} generated",
                      variant, label, n_real, n_generated));
    if (static_cast<Index>(n_real) < min_rows)
      throw core::InputError(
          rl, "labels",
          fmt::format("class {} has {} sequence(s) per set; the unbiased estimate of variant {} "
                      "needs at least 2",
                      label, n_real, variant));
  }

  for (const auto& [label, count] : counts) {
    const size_t n = sagcn ? std::min<size_t>(count.first, options.max_per_class) : count.first;
    const RowMatrix x = GatherRows(real.rows, real_groups.at(label), n);
    const RowMatrix y = GatherRows(generated.rows, generated_groups.at(label), n);
    const MmdCurves curves = ComputeMmdCurves({x, real.frames}, {y, generated.frames}, options);
    ClassMmd score;
    score.label = label;
    score.n_real = static_cast<int64_t>(n);
    score.n_generated = static_cast<int64_t>(n);
    Reduce(options.variant, curves, &score.mmd_a, &score.mmd_s);
    result.classes.push_back(score);
  }
  if (sagcn) {
    result.per_class = true;
    std::vector<double> a, s;
    for (const ClassMmd& c : result.classes) {
      a.push_back(c.mmd_a);
      s.push_back(c.mmd_s);
    }
    result.mmd_a = Mean(a);
    result.mmd_s = Mean(s);
  }
  return result;
}

}  // namespace dsag::metrics
