#include "metrics/files.h"

#include <spdlog/spdlog.h>

#include <filesystem>

#include "core/error.h"
#include "metrics/arrays.h"

namespace dsag::metrics {

MmdResult MmdFromFiles(const MmdFiles& files, const MmdOptions& options) {
  if (files.real_labels.empty() != files.generated_labels.empty())
    throw core::UsageError(
        "give labels for both sets (--labels-real and --labels-generated) or "
        "for neither");
  const MotionArray real = LoadMotionArray(files.real);
  const MotionArray generated = LoadMotionArray(files.generated);
  CheckSameLayout(real, generated);
  std::vector<int64_t> real_labels, generated_labels;
  if (!files.real_labels.empty()) {
    real_labels = LoadLabels(files.real_labels, real.n, files.num_classes);
    generated_labels = LoadLabels(files.generated_labels, generated.n, files.num_classes);
  }
  return ComputeMmd(real.View(), generated.View(), real_labels, generated_labels, options,
                    files.real, files.generated, files.real_labels, files.generated_labels);
}

FidRun FidFromFiles(const FidFiles& files, const FrechetOptions& options) {
  std::error_code error;
  if (!files.save_stats.empty() && std::filesystem::exists(files.save_stats, error))
    throw core::InputError(files.save_stats, "",
                           "exists; statistics are never overwritten (remove it first)");
  FidRun run;
  run.real = LoadGaussianStats(files.real);
  const auto warn_rank = [](const GaussianStats& s, const std::string& name) {
    if (s.count > 0 && s.count <= s.mu.size())
      spdlog::warn("{}: N = {} features of D = {}: the covariance is rank-deficient (N <= D); "
                   "the FID is unreliable, use more samples",
                   name, s.count, s.mu.size());
  };
  warn_rank(run.real, files.real);
  if (files.generated.empty()) {
    // pytorch-fid's --save-stats habit: one input, its statistics only.
    if (files.save_stats.empty())
      throw core::UsageError("give --generated (or a second input), or --save-stats to save the "
                             "statistics of one input");
    SaveGaussianStats(files.save_stats, run.real);
    run.stats_only = true;
    return run;
  }
  run.generated = LoadGaussianStats(files.generated);
  warn_rank(run.generated, files.generated);
  run.result = FrechetDistance(run.real, run.generated, options, files.real, files.generated);
  if (!files.save_stats.empty()) SaveGaussianStats(files.save_stats, run.real);
  return run;
}

DiversityResult DiversityFromFiles(const std::string& features, const std::string& labels,
                                   const DiversityOptions& options) {
  const FeatureArray f = LoadFeatures(features);
  const std::vector<int64_t> l = LoadLabels(labels, f.n, options.num_classes);
  return ComputeDiversity(f.View(), l, options, features, labels);
}

}  // namespace dsag::metrics
