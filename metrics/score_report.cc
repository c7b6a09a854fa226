#include "metrics/score_report.h"

#include <fmt/core.h>

#include <cmath>
#include <stdexcept>

#include "core/error.h"
#include "metrics/report.h"

namespace dsag::metrics {
namespace {

using nlohmann::ordered_json;

ordered_json Optional(const std::optional<double>& v) {
  if (!v || !std::isfinite(*v)) return nullptr;
  return *v;
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

std::string PresetText(const ScoreOptions& o) {
  switch (o.preset) {
    case Preset::kAll:
      return "every generated sample";
    case Preset::kPerClass:
      return fmt::format("{} generated per class", o.per_class);
    case Preset::kTestCounts:
      return "the real split's count per class";
  }
  return "";
}

std::string Csv(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string Latex(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '_' || c == '%' || c == '&' || c == '#' || c == '$') out += '\\';
    out += c;
  }
  return out;
}

}  // namespace

const std::vector<std::string>& TableMetrics() {
  static const std::vector<std::string> k = {"mmd_a", "mmd_s", "fid", "diversity", "multimodality",
                                             "accuracy"};
  return k;
}

std::string MetricLabel(const std::string& name) {
  if (name == "mmd_a") return "MMD-A";
  if (name == "mmd_s") return "MMD-S";
  if (name == "fid") return "FID";
  if (name == "diversity") return "DS";
  if (name == "multimodality") return "MS";
  if (name == "accuracy") return "Acc.";
  return name;
}

bool HigherIsBetter(const std::string& name) { return name == "accuracy"; }

std::string FormatWithInterval(double mean, double half_width) {
  int decimals;
  if (!(half_width > 1e-9 * std::max(1.0, std::abs(mean)))) half_width = 0;  // rounding noise
  if (std::abs(mean) < 1e-12) mean = 0;
  if (half_width > 0 && std::isfinite(half_width)) {
    decimals = 1 - static_cast<int>(std::floor(std::log10(half_width)));
  } else {
    const double a = std::abs(mean);
    decimals = a > 0 ? 3 - static_cast<int>(std::floor(std::log10(a))) : 2;
  }
  decimals = std::clamp(decimals, 0, 8);
  return fmt::format("{:.{}f}±{:.{}f}", mean, decimals, half_width, decimals);
}

ordered_json ScoreJson(const ScoreResult& r, const ScoreOptions& o,
                       const std::vector<std::string>& class_names, const ordered_json& inputs,
                       const ordered_json& classifier, const std::string& version,
                       bool with_timings) {
  ordered_json j;
  j["format"] = "dsag-metrics";
  j["format_version"] = 1;
  j["dsag_version"] = version;
  ordered_json summary = ordered_json::object();
  for (const MetricSummary& s : Summarize(r, o.interval)) summary[s.name] = IntervalJson(s.interval);
  j["summary"] = summary;
  j["real_accuracy"] = Optional(r.real_accuracy);
  ordered_json p;
  p["preset"] = o.preset_name.empty() ? ordered_json(nullptr) : ordered_json(o.preset_name);
  p["draw"] = PresetText(o);
  p["per_class"] = o.preset == Preset::kPerClass ? ordered_json(o.per_class) : ordered_json(nullptr);
  p["repeats"] = o.repeats;
  p["seed"] = o.seed;
  p["seed_stream"] =
      "replication r: draws from mt19937_64(splitmix64(splitmix64(seed) ^ (r+1))), classes in "
      "table order, generated then real; diversity/multimodality RandomState((seed + r) mod 2^32)";
  p["mmd_variant"] = MmdVariantName(o.mmd_variant);
  p["mmd_bandwidths"] = MmdBandwidths();
  p["mmd_pairing"] = "both sides drawn to the smaller per-class count";
  p["length_policy"] = LengthPolicyName(o.length);
  p["frames"] = r.frames;
  p["values_per_frame"] = r.dim;
  p["interval"] = IntervalRuleName(o.interval);
  p["interval_formula"] = o.interval == IntervalRule::kStandardError ? "mean ± 1.96·σ/√R (σ population)"
                                                                    : "mean ± 1.96·σ² (ACTOR's tables)";
  p["diversity_pairs"] = o.diversity_pairs;
  p["multimodality_pairs"] = o.multimodality_pairs;
  p["fid_ground_truth"] = "every real sample of the scored classes";
  p["draws_are_whole_set"] = r.draws_are_whole_set;
  p["generated_replications"] = r.generated_replications;
  p["mmd_computations"] = r.mmd_computations;
  p["with_classifier"] = r.with_classifier;
  j["protocol"] = p;
  j["inputs"] = inputs;
  j["classifier"] = classifier;
  j["units"] = {{"real_median_spread_m", r.real_spread},
                {"generated_median_spread_m", r.generated_spread}};
  ordered_json classes = ordered_json::array();
  for (const ClassCounts& k : r.classes) {
    ordered_json c;
    c["index"] = k.index;
    c["name"] = k.index < static_cast<int>(class_names.size()) ? class_names[k.index] : "";
    c["real"] = k.real;
    c["generated"] = k.generated;
    c["drawn"] = k.drawn;
    c["mmd_pairs"] = k.mmd_pairs;
    std::vector<double> fid, mmd, accuracy;
    bool fid_all = r.with_classifier;
    for (const ReplicationScores& rep : r.replications) {
      if (k.index < static_cast<int>(rep.class_fid.size()) && rep.class_fid[k.index])
        fid.push_back(*rep.class_fid[k.index]);
      else
        fid_all = false;
      if (k.index < static_cast<int>(rep.class_mmd_a.size()) && rep.class_mmd_a[k.index])
        mmd.push_back(*rep.class_mmd_a[k.index]);
      if (k.index < static_cast<int>(rep.class_accuracy.size()) && rep.class_accuracy[k.index])
        accuracy.push_back(*rep.class_accuracy[k.index]);
    }
    c["fid"] = fid_all && !fid.empty() ? ordered_json(Mean(fid)) : ordered_json(nullptr);
    c["mmd_a"] = mmd.size() == r.replications.size() && !mmd.empty() ? ordered_json(Mean(mmd))
                                                                       : ordered_json(nullptr);
    c["fid_rank_deficient"] = k.fid_rank_deficient;
    c["accuracy"] = accuracy.size() == r.replications.size() && !accuracy.empty() ? ordered_json(Mean(accuracy))
                                                                                  : ordered_json(nullptr);
    classes.push_back(c);
  }
  j["classes"] = classes;
  ordered_json reps = ordered_json::array();
  for (size_t i = 0; i < r.replications.size(); ++i) {
    const ReplicationScores& rep = r.replications[i];
    ordered_json e;
    e["replication"] = i;
    e["mmd_a"] = rep.mmd_a;
    e["mmd_s"] = rep.mmd_s;
    e["fid"] = Optional(rep.fid);
    e["diversity_gen"] = Optional(rep.diversity_gen);
    e["diversity_real"] = Optional(rep.diversity_real);
    e["multimodality_gen"] = Optional(rep.multimodality_gen);
    e["multimodality_real"] = Optional(rep.multimodality_real);
    e["accuracy"] = Optional(rep.accuracy);
    reps.push_back(e);
  }
  j["replications"] = reps;
  j["notes"] = r.notes;
  if (with_timings)
    j["timings"] = {{"mmd_s", r.seconds_mmd},
                    {"fid_accuracy_s", r.seconds_fid},
                    {"diversity_s", r.seconds_diversity}};
  return j;
}

std::string ProtocolLine(const nlohmann::json& j) {
  const auto& p = j.at("protocol");
  return fmt::format(
      "MMD variant {}, length {} to T={}, {}, R={} replications, seed {}, interval {}{}",
      p.at("mmd_variant").get<std::string>(), p.at("length_policy").get<std::string>(),
      p.at("frames").get<int64_t>(), p.at("draw").get<std::string>(), p.at("repeats").get<int>(),
      p.at("seed").get<uint64_t>(), p.at("interval_formula").get<std::string>(),
      p.at("with_classifier").get<bool>() ? "" : "; no classifier (MMD only)");
}

std::string ScoreMarkdown(const nlohmann::json& j) {
  const auto& s = j.at("summary");
  std::string head = "|", rule = "|", row = "|";
  for (const std::string& m : TableMetrics()) {
    head += " " + MetricLabel(m) + (HigherIsBetter(m) ? " ↑" : " ↓") + " |";
    rule += "---|";
    if (s.contains(m))
      row += " " + FormatWithInterval(s[m].at("mean").get<double>(),
                                      s[m].at("half_width").get<double>()) + " |";
    else
      row += " – |";
  }
  std::string out = "# Scores\n\n" + head + "\n" + rule + "\n" + row + "\n\n" + ProtocolLine(j) + "\n";
  if (!j.at("real_accuracy").is_null())
    out += fmt::format("\nClassifier accuracy on the real split: {:.4f}\n",
                       j["real_accuracy"].get<double>());
  for (const auto& n : j.at("notes")) out += "\nNote: " + n.get<std::string>() + "\n";
  return out;
}

std::string ScoreCsv(const nlohmann::json& j) {
  std::string out = "metric,mean,half_width,sigma,count,rule\n";
  for (const auto& [name, v] : j.at("summary").items())
    out += fmt::format("{},{:.17g},{:.17g},{:.17g},{},{}\n", name, v.at("mean").get<double>(),
                       v.at("half_width").get<double>(), v.at("sigma").get<double>(),
                       v.at("count").get<int64_t>(), v.at("rule").get<std::string>());
  return out;
}

std::string PerClassCsv(const nlohmann::json& j) {
  std::string out = "index,name,real,generated,drawn,mmd_pairs,fid,mmd_a,fid_rank_deficient,accuracy\n";
  auto num = [](const nlohmann::json& v) {
    return v.is_null() ? std::string() : fmt::format("{:.17g}", v.get<double>());
  };
  for (const auto& c : j.at("classes"))
    out += fmt::format("{},{},{},{},{},{},{},{},{},{}\n", c.at("index").get<int>(),
                       Csv(c.at("name").get<std::string>()), c.at("real").get<int64_t>(),
                       c.at("generated").get<int64_t>(), c.at("drawn").get<int64_t>(),
                       c.at("mmd_pairs").get<int64_t>(), num(c.at("fid")), num(c.at("mmd_a")),
                       c.at("fid_rank_deficient").get<bool>() ? 1 : 0,
                       c.contains("accuracy") ? num(c.at("accuracy")) : std::string());
  return out;
}

std::string ScoreText(const nlohmann::json& j) {
  std::string out;
  const auto& s = j.at("summary");
  for (const std::string& m : TableMetrics())
    if (s.contains(m))
      out += fmt::format("  {:<6} {}\n", MetricLabel(m),
                         FormatWithInterval(s[m].at("mean").get<double>(),
                                            s[m].at("half_width").get<double>()));
  if (!j.at("real_accuracy").is_null())
    out += fmt::format("  real-split accuracy {:.4f}\n", j["real_accuracy"].get<double>());
  out += "  " + ProtocolLine(j) + "\n";
  for (const auto& n : j.at("notes")) out += "  note: " + n.get<std::string>() + "\n";
  return out;
}

GateResult CompareToBaseline(const nlohmann::json& current, const nlohmann::json& baseline,
                             const GateOptions& o, const std::string& source) {
  if (!baseline.is_object() || !baseline.contains("summary") || !baseline["summary"].is_object())
    throw core::InputError(source, "summary",
                           "missing: expected a metrics.json written by dsag metrics score");
  GateResult g;
  const auto& cur = current.at("summary");
  for (const std::string& m : TableMetrics()) {
    if (!baseline["summary"].contains(m)) continue;
    const auto& b = baseline["summary"][m];
    if (!b.is_object() || !b.contains("mean") || !b["mean"].is_number() ||
        !b.contains("half_width") || !b["half_width"].is_number())
      throw core::InputError(source, "summary." + m, "expected an object with numbers mean and half_width");
    if (!cur.contains(m)) {
      g.missing.push_back(m);
      continue;
    }
    GateRow row;
    row.metric = m;
    row.baseline = b["mean"].get<double>();
    row.baseline_half_width = b["half_width"].get<double>();
    row.current = cur[m].at("mean").get<double>();
    const double tol = o.tolerance_abs >= 0 ? o.tolerance_abs : std::abs(row.baseline) * o.tolerance;
    row.allowed = std::max(tol, row.baseline_half_width);
    const double worse = HigherIsBetter(m) ? row.baseline - row.current : row.current - row.baseline;
    row.regressed = worse > tol && worse > row.baseline_half_width;
    row.improved = -worse > row.allowed;
    g.regressed = g.regressed || row.regressed;
    g.rows.push_back(row);
  }
  if (g.rows.empty() && g.missing.empty())
    throw core::InputError(source, "summary", "holds none of mmd_a, mmd_s, fid, diversity, multimodality, accuracy");
  return g;
}

std::string GateMarkdown(const GateResult& g, const GateOptions& o, const std::string& source) {
  std::string out = "# Comparison with the baseline\n\nBaseline: `" + source + "`; tolerance " +
                    (o.tolerance_abs >= 0 ? fmt::format("{} absolute", o.tolerance_abs)
                                          : fmt::format("{}% relative", o.tolerance * 100)) +
                    ", and beyond the baseline's interval.\n\n";
  out += "| metric | baseline | this run | change | verdict |\n|---|---|---|---|---|\n";
  for (const GateRow& r : g.rows)
    out += fmt::format("| {} {} | {:.6g} ± {:.3g} | {:.6g} | {:+.6g} | {} |\n", MetricLabel(r.metric),
                       HigherIsBetter(r.metric) ? "↑" : "↓", r.baseline, r.baseline_half_width,
                       r.current, r.current - r.baseline,
                       r.regressed ? "**regressed**" : r.improved ? "improved" : "same");
  for (const std::string& m : g.missing)
    out += "| " + MetricLabel(m) + " | in the baseline | missing | | **missing** |\n";
  out += g.regressed ? "\nResult: **regression** (exit 3).\n" : "\nResult: no regression.\n";
  return out;
}

std::string MetricsTable(const std::vector<nlohmann::json>& runs,
                         const std::vector<std::string>& names, TableFormat format) {
  if (runs.size() != names.size()) throw std::logic_error("MetricsTable: names and runs differ");
  std::vector<std::string> columns;
  for (const std::string& m : TableMetrics())
    for (const auto& r : runs)
      if (r.at("summary").contains(m)) {
        columns.push_back(m);
        break;
      }
  auto cell = [](const nlohmann::json& r, const std::string& m, bool latex) {
    if (!r.at("summary").contains(m)) return std::string(latex ? "--" : "–");
    std::string s = FormatWithInterval(r["summary"][m].at("mean").get<double>(),
                                       r["summary"][m].at("half_width").get<double>());
    if (latex) {
      const size_t pm = s.find("±");
      s = "$" + s.substr(0, pm) + "^{\\pm " + s.substr(pm + std::string("±").size()) + "}$";
    }
    return s;
  };
  std::string out;
  if (format == TableFormat::kCsv) {
    out = "run";
    for (const auto& m : columns) out += "," + m + "_mean," + m + "_half_width";
    out += "\n";
    for (size_t i = 0; i < runs.size(); ++i) {
      out += Csv(names[i]);
      for (const auto& m : columns) {
        if (runs[i]["summary"].contains(m))
          out += fmt::format(",{:.17g},{:.17g}", runs[i]["summary"][m]["mean"].get<double>(),
                             runs[i]["summary"][m]["half_width"].get<double>());
        else
          out += ",,";
      }
      out += "\n";
    }
    return out;
  }
  if (format == TableFormat::kLatex) {
    out = "\\begin{tabular}{l" + std::string(columns.size(), 'c') + "}\n\\toprule\nMethod";
    for (const auto& m : columns)
      out += " & " + MetricLabel(m) + (HigherIsBetter(m) ? " $\\uparrow$" : " $\\downarrow$");
    out += " \\\\\n\\midrule\n";
    for (size_t i = 0; i < runs.size(); ++i) {
      out += Latex(names[i]);
      for (const auto& m : columns) out += " & " + cell(runs[i], m, true);
      out += " \\\\\n";
    }
    return out + "\\bottomrule\n\\end{tabular}\n";
  }
  out = "| run |";
  for (const auto& m : columns) out += " " + MetricLabel(m) + (HigherIsBetter(m) ? " ↑" : " ↓") + " |";
  out += "\n|---|" ;
  for (size_t k = 0; k < columns.size(); ++k) out += "---|";
  out += "\n";
  for (size_t i = 0; i < runs.size(); ++i) {
    out += "| " + names[i] + " |";
    for (const auto& m : columns) out += " " + cell(runs[i], m, false) + " |";
    out += "\n";
  }
  return out;
}

}  // namespace dsag::metrics
