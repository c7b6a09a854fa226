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
  int64_t classes_scored = 0;           // Classes with samples: multimodality's classes.
  std::vector<int64_t> absent_classes;  // Classes 0..C-1 without a sample, left out.
  int64_t self_pairs = 0;               // Multimodality pairs that drew one sample twice.
};

// Features are (N, D) rows, labels (N,) in [0, C). Multimodality is over the
// classes that occur (the reference loops forever on an absent one; those are
// listed in absent_classes); a class of one sample pairs it with itself, as
// the reference does (counted in self_pairs). A label out of range or a
// length mismatch is a core::InputError naming `labels_source` (or
// `source` when that is "") and the index. Distances are Euclidean, in
// float64, computed without overflow (features of 1e200 are fine); a mean
// beyond double's range is an InputError naming `source`.
DiversityResult ComputeDiversity(const Eigen::Ref<const RowMatrix>& features,
                                 const std::vector<int64_t>& labels,
                                 const DiversityOptions& options,
                                 const std::string& source = "features",
                                 const std::string& labels_source = "");

}  // namespace dsag::metrics
