#include "metrics/diversity.h"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "metrics/numpy_random.h"

namespace dsag::metrics {

std::string DiversityOptions::Check() const {
  if (seed < 0 || seed > int64_t{0xFFFFFFFF})
    return fmt::format("seed must be in [0, 2^32 - 1] (NumPy's RandomState), found {}", seed);
  if (diversity_pairs < 1)
    return fmt::format("diversity_pairs must be >= 1, found {}", diversity_pairs);
  if (multimodality_pairs < 1)
    return fmt::format("multimodality_pairs must be >= 1, found {}", multimodality_pairs);
  if (num_classes < 0) return fmt::format("num_classes must be >= 0, found {}", num_classes);
  return "";
}

DiversityResult ComputeDiversity(const Eigen::Ref<const RowMatrix>& features,
                                 const std::vector<int64_t>& labels,
                                 const DiversityOptions& options, const std::string& source,
                                 const std::string& labels_source) {
  if (const std::string error = options.Check(); !error.empty()) throw core::UsageError(error);
  const std::string& label_file = labels_source.empty() ? source : labels_source;
  const int64_t n = features.rows();
  if (n < 1) throw core::InputError(source, "features", "expected at least 1 row, found 0");
  if (static_cast<int64_t>(labels.size()) != n)
    throw core::InputError(
        label_file, "labels",
        fmt::format("expected {} labels (one per feature row), found {}", n, labels.size()));
  int64_t classes = options.num_classes;
  if (classes == 0) classes = *std::max_element(labels.begin(), labels.end()) + 1;
  std::vector<int64_t> members(static_cast<size_t>(std::max<int64_t>(classes, 0)), 0);
  for (int64_t i = 0; i < n; ++i) {
    const int64_t label = labels[i];
    if (label < 0 || label >= classes)
      throw core::InputError(
          label_file, "labels",
          fmt::format("label {} at index {} is outside [0, {})", label, i, classes));
    ++members[label];
  }
  // Classes without a sample are left out of multimodality (the reference
  // would loop forever on them) and listed.
  DiversityResult result;
  for (int64_t c = 0; c < classes; ++c)
    if (members[c] == 0) result.absent_classes.push_back(c);
  const int64_t present = classes - static_cast<int64_t>(result.absent_classes.size());

  LegacyRandomState random(static_cast<uint32_t>(options.seed));
  result.n = n;
  result.num_classes = classes;
  auto draw = [&] {
    ++result.draws;
    return random.RandInt(n);
  };
  // stableNorm: no overflow of the squares for large but finite features.
  auto distance = [&](int64_t i, int64_t j) {
    return (features.row(i) - features.row(j)).stableNorm();
  };

  // np.random.randint(0, N, 200) twice: all first indices, then all second ones.
  std::vector<int64_t> first(options.diversity_pairs), second(options.diversity_pairs);
  for (auto& i : first) i = draw();
  for (auto& j : second) j = draw();
  double diversity = 0.0;
  for (int k = 0; k < options.diversity_pairs; ++k) diversity += distance(first[k], second[k]);
  result.diversity = diversity / options.diversity_pairs;

  std::vector<int64_t> quotas(classes, options.multimodality_pairs);
  for (const int64_t c : result.absent_classes) quotas[c] = 0;
  int64_t open = present;  // Classes whose quota is not spent.
  double multimodality = 0.0;
  while (open > 0) {
    const int64_t i = draw();
    const int64_t label = labels[i];
    if (quotas[label] == 0) continue;
    int64_t j = draw();
    while (labels[j] != label) j = draw();
    // A class of one sample pairs it with itself, as the reference does.
    result.self_pairs += i == j;
    if (--quotas[label] == 0) --open;
    multimodality += distance(i, j);
  }
  result.classes_scored = present;
  result.multimodality =
      multimodality / (static_cast<double>(options.multimodality_pairs) * present);
  if (!std::isfinite(result.diversity) || !std::isfinite(result.multimodality))
    throw core::InputError(source, "features",
                           "distances between these features exceed double precision's range "
                           "(values near 1e308): rescale them");
  return result;
}

}  // namespace dsag::metrics
