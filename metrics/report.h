// JSON objects and human text for the metrics results. Every output names the
// formula it used (variant, estimate, reduction), so numbers from the two
// published MMD conventions cannot be mixed up. A non-finite result is never
// printed: the writers throw std::logic_error instead (an internal error).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "metrics/diversity.h"
#include "metrics/files.h"
#include "metrics/frechet.h"
#include "metrics/mmd.h"
#include "metrics/replication.h"

namespace dsag::metrics {

nlohmann::ordered_json MmdJson(const MmdResult& result, const MmdOptions& options);
std::string MmdText(const MmdResult& result, const MmdOptions& options);
// `metrics mmd`'s output: the above with "inputs" (what was read and how it
// was brought to T) and class names beside the labels.
nlohmann::ordered_json MmdRunJson(const MmdRun& run, const MmdOptions& options);
std::string MmdRunText(const MmdRun& run, const MmdOptions& options);

// `real` / `generated` give the counts (0 when loaded from saved statistics).
nlohmann::ordered_json FrechetJson(const FrechetResult& result, const GaussianStats& real,
                                   const GaussianStats& generated);
std::string FrechetText(const FrechetResult& result, const GaussianStats& real,
                        const GaussianStats& generated);

nlohmann::ordered_json DiversityJson(const DiversityResult& result,
                                     const DiversityOptions& options);
std::string DiversityText(const DiversityResult& result, const DiversityOptions& options);

// {"mean", "half_width", "sigma", "count", "rule"}.
nlohmann::ordered_json IntervalJson(const Interval& interval);

}  // namespace dsag::metrics
