#include "metrics/replication.h"

#include <fmt/core.h>

#include <cmath>

#include "core/error.h"

namespace dsag::metrics {

const char* IntervalRuleName(IntervalRule rule) {
  return rule == IntervalRule::kStandardError ? "standard_error" : "actor_variance";
}

IntervalRule ParseIntervalRule(const std::string& name) {
  if (name == "standard_error") return IntervalRule::kStandardError;
  if (name == "actor_variance") return IntervalRule::kActorVariance;
  throw core::UsageError(
      fmt::format("unknown interval rule '{}': expected standard_error or actor_variance", name));
}

Interval SummarizeReplications(const std::vector<double>& values, IntervalRule rule) {
  if (values.empty()) throw core::UsageError("no replications to summarise");
  for (size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i]))
      throw core::UsageError(fmt::format("replication {} is not finite ({})", i, values[i]));
  Interval out;
  out.rule = rule;
  out.count = static_cast<int64_t>(values.size());
  const double r = static_cast<double>(values.size());
  double sum = 0.0;
  for (double v : values) sum += v;
  out.mean = sum / r;
  double squares = 0.0;
  for (double v : values) squares += (v - out.mean) * (v - out.mean);
  const double variance = squares / r;  // ddof 0, as np.std / np.var default.
  out.sigma = std::sqrt(variance);
  out.half_width =
      rule == IntervalRule::kStandardError ? 1.96 * out.sigma / std::sqrt(r) : 1.96 * variance;
  return out;
}

}  // namespace dsag::metrics
