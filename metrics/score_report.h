// What `dsag metrics score` writes (docs/METRICS.md): metrics.json (every
// number, every replication, the protocol, the inputs), metrics.md (a
// Table-2-style row), metrics.csv, per_class.csv; the CI gate against a
// baseline metrics.json; and `dsag metrics table` over many runs.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "metrics/score.h"

namespace dsag::metrics {

// The column order of every table: the paper's five metrics, then accuracy.
const std::vector<std::string>& TableMetrics();
// "MMD-A", "MMD-S", "FID", "DS", "MS", "Acc." for those names.
std::string MetricLabel(const std::string& name);
// Lower is better for all but accuracy.
bool HigherIsBetter(const std::string& name);

// The whole metrics.json. `inputs` (paths, checksums, class table) and
// `classifier` (its sidecar, or null) are filled by the caller; `version` is
// dsag's. Deterministic: timings live under "timings" only.
nlohmann::ordered_json ScoreJson(const ScoreResult& result, const ScoreOptions& options,
                                 const std::vector<std::string>& class_names,
                                 const nlohmann::ordered_json& inputs,
                                 const nlohmann::ordered_json& classifier,
                                 const std::string& version, bool with_timings);

// The one-line description of the protocol under every table.
std::string ProtocolLine(const nlohmann::json& metrics_json);
// metrics.md: a heading, the Table-2-style row and the protocol line.
std::string ScoreMarkdown(const nlohmann::json& metrics_json);
// metrics.csv: metric,mean,half_width,sigma,count,rule.
std::string ScoreCsv(const nlohmann::json& metrics_json);
// per_class.csv: index,name,real,generated,drawn,mmd_pairs,fid,mmd_a,fid_rank_deficient.
std::string PerClassCsv(const nlohmann::json& metrics_json);
// The one-screen summary for stderr.
std::string ScoreText(const nlohmann::json& metrics_json);

// "12.3±0.45"-style text, digits chosen from the interval.
std::string FormatWithInterval(double mean, double half_width);

struct GateOptions {
  double tolerance = 0.05;      // relative to the baseline's value
  double tolerance_abs = -1.0;  // >= 0: an absolute tolerance instead
};
struct GateRow {
  std::string metric;
  double baseline = 0, current = 0, baseline_half_width = 0, allowed = 0;
  bool regressed = false, improved = false;
};
struct GateResult {
  std::vector<GateRow> rows;
  bool regressed = false;
  std::vector<std::string> missing;  // metrics of the baseline this run lacks
};
// A metric regresses when it is worse than the baseline by more than the
// tolerance and by more than the baseline's interval half-width. InputError
// naming `baseline_source` for a file that is not a metrics.json.
GateResult CompareToBaseline(const nlohmann::json& current, const nlohmann::json& baseline,
                             const GateOptions& options, const std::string& baseline_source);
std::string GateMarkdown(const GateResult& gate, const GateOptions& options,
                         const std::string& baseline_source);

enum class TableFormat { kMarkdown, kLatex, kCsv };
// Rows = runs (named by `names`), columns = TableMetrics() present in any run.
std::string MetricsTable(const std::vector<nlohmann::json>& runs,
                         const std::vector<std::string>& names, TableFormat format);

}  // namespace dsag::metrics
