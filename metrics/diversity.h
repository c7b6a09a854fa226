// Diversity and multimodality of one set's features (EricGuo5513/action-to-motion
// eval_scripts/final_evaluation.py calculate_diversity_multimodality; ACTOR
// copies it), drawing indices from NumPy's legacy RandomState stream so the
// numbers equal the reference's for the same seed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "metrics/mmd.h"

namespace dsag::metrics {

struct DiversityOptions {
  int64_t seed = 0;              // RandomState seed, in [0, 2^32 - 1].
  int diversity_pairs = 200;     // The reference's diversity_times.
  int multimodality_pairs = 20;  // Pairs per class: the reference's multimodality_times.
  int64_t num_classes = 0;       // Classes 0..C-1; 0 means max label + 1.

  // "" when valid, else the reason.
  std::string Check() const;
};

struct DiversityResult {
  double diversity = 0.0;      // Mean distance of diversity_pairs random pairs.
  double multimodality = 0.0;  // Mean distance of same-class pairs, multimodality_pairs per class.
  int64_t n = 0;
  int64_t num_classes = 0;
  int64_t draws = 0;  // randint calls made in total (diagnostic).
};

// Features are (N, D) rows, labels (N,) in [0, C). Every class 0..C-1 must
// occur (the reference loops forever otherwise): a missing one, a label out of
// range or a length mismatch is a core::InputError naming `labels_source` (or
// `source` when that is "") and the index. Distances are Euclidean, in
// float64, computed without overflow (features of 1e200 are fine); a mean
// beyond double's range is an InputError naming `source`.
DiversityResult ComputeDiversity(const Eigen::Ref<const RowMatrix>& features,
                                 const std::vector<int64_t>& labels,
                                 const DiversityOptions& options,
                                 const std::string& source = "features",
                                 const std::string& labels_source = "");

}  // namespace dsag::metrics
