// Summary of a metric over R replications (PROTOCOL.md §5).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dsag::metrics {

enum class IntervalRule {
  // mean ± 1.96 σ / √R with σ the population standard deviation
  // (action-to-motion, confirmed by its maintainer). The default.
  kStandardError,
  // mean ± 1.96 · var (population variance), what ACTOR's tables print
  // (src/evaluate/tables/easy_table.py); offered only to compare with them.
  kActorVariance,
};

// "standard_error" / "actor_variance".
const char* IntervalRuleName(IntervalRule rule);
// Throws core::UsageError for other names.
IntervalRule ParseIntervalRule(const std::string& name);

struct Interval {
  double mean = 0.0;
  double half_width = 0.0;  // The ± term.
  double sigma = 0.0;       // Population standard deviation.
  int64_t count = 0;        // R.
  IntervalRule rule = IntervalRule::kStandardError;
};

// Throws core::UsageError for no values or a non-finite one.
Interval SummarizeReplications(const std::vector<double>& values,
                               IntervalRule rule = IntervalRule::kStandardError);

}  // namespace dsag::metrics
