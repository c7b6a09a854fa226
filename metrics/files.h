// File-level entry points of `dsag metrics mmd|fid|diversity`: load the
// arrays, check them against each other, compute. The command-line layer only
// parses flags and prints what these return.
#pragma once

#include <cstdint>
#include <string>

#include "metrics/diversity.h"
#include "metrics/frechet.h"
#include "metrics/mmd.h"

namespace dsag::metrics {

struct MmdFiles {
  std::string real;         // .npy (N, T, D), (N, T, J, 3) or (N, T, P, J, 3).
  std::string generated;    // Same layout as `real`.
  std::string real_labels;  // Optional .npy (N,) integers; both or neither.
  std::string generated_labels;
  int64_t num_classes = 0;  // > 0: labels must lie in [0, num_classes).
};

MmdResult MmdFromFiles(const MmdFiles& files, const MmdOptions& options);

struct FidFiles {
  std::string real;        // Ground truth: (N, D) features .npy or mu/sigma .npz.
  std::string generated;   // Same.
  std::string save_stats;  // Optional: write the real set's mu/sigma here (never overwritten).
};

struct FidRun {
  GaussianStats real;
  GaussianStats generated;
  FrechetResult result;
  bool stats_only = false;  // No generated input: the real statistics were saved, no FID.
};

// Refuses an existing save_stats path before reading anything. Without
// `generated`, saves the real side's statistics only (needs save_stats).
FidRun FidFromFiles(const FidFiles& files, const FrechetOptions& options);

// Features (N, D) and labels (N,) .npy files.
DiversityResult DiversityFromFiles(const std::string& features, const std::string& labels,
                                   const DiversityOptions& options);

}  // namespace dsag::metrics
