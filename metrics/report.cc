#include "metrics/report.h"

#include <fmt/core.h>

#include <cmath>
#include <stdexcept>

namespace dsag::metrics {
namespace {

double Finite(double value, const char* name) {
  if (!std::isfinite(value))
    throw std::logic_error(fmt::format("{} is not finite ({}); refusing to print it", name, value));
  return value;
}

const char* EstimateName(MmdVariant variant) {
  return variant == MmdVariant::kDsag ? "biased_mmd2" : "sqrt_unbiased_mmd2";
}

const char* ReductionName(MmdVariant variant) {
  return variant == MmdVariant::kDsag ? "mean_of_running_max_over_bandwidths"
                                      : "max_over_bandwidths_skipping_nan";
}

}  // namespace

nlohmann::ordered_json MmdJson(const MmdResult& result, const MmdOptions& options) {
  nlohmann::ordered_json out;
  if (options.compute_a) out["mmd_a"] = Finite(result.mmd_a, "mmd_a");
  if (options.compute_s) out["mmd_s"] = Finite(result.mmd_s, "mmd_s");
  out["variant"] = MmdVariantName(result.variant);
  out["n_real"] = result.n_real;
  out["n_generated"] = result.n_generated;
  out["frames"] = result.frames;
  out["values_per_frame"] = result.dim;
  out["estimate"] = EstimateName(result.variant);
  out["reduction"] = ReductionName(result.variant);
  out["pooling"] = result.per_class ? "mean_over_classes" : "pooled";
  out["bandwidths"] = MmdBandwidths();
  if (!result.classes.empty()) {
    nlohmann::ordered_json classes = nlohmann::ordered_json::array();
    for (const ClassMmd& c : result.classes) {
      nlohmann::ordered_json entry;
      entry["label"] = c.label;
      entry["n_real"] = c.n_real;
      entry["n_generated"] = c.n_generated;
      if (options.compute_a) entry["mmd_a"] = Finite(c.mmd_a, "class mmd_a");
      if (options.compute_s) entry["mmd_s"] = Finite(c.mmd_s, "class mmd_s");
      classes.push_back(entry);
    }
    out["classes"] = classes;
  }
  if (!result.one_sided.empty()) {
    nlohmann::ordered_json left = nlohmann::ordered_json::array();
    for (const auto& c : result.one_sided)
      left.push_back({{"label", c.label}, {"n_real", c.n_real}, {"n_generated", c.n_generated}});
    out["classes_left_out"] = left;
  }
  return out;
}

std::string MmdText(const MmdResult& result, const MmdOptions& options) {
  std::string out;
  if (options.compute_a) out += fmt::format("MMD-A  {:.6g}\n", Finite(result.mmd_a, "mmd_a"));
  if (options.compute_s) out += fmt::format("MMD-S  {:.6g}\n", Finite(result.mmd_s, "mmd_s"));
  out += fmt::format("variant {}: {}, {}, {}\n", MmdVariantName(result.variant),
                     EstimateName(result.variant), ReductionName(result.variant),
                     result.per_class ? "mean over classes" : "classes pooled");
  out += fmt::format("N real {}, generated {}; T {}; {} values per frame; bandwidths 1e-4..1e9\n",
                     result.n_real, result.n_generated, result.frames, result.dim);
  if (!result.classes.empty()) {
    out += "class      n    MMD-A        MMD-S\n";
    for (const ClassMmd& c : result.classes)
      out += fmt::format("{:<6} {:>6}    {:<12.6g} {:.6g}\n", c.label, c.n_real,
                         options.compute_a ? Finite(c.mmd_a, "class mmd_a") : 0.0,
                         options.compute_s ? Finite(c.mmd_s, "class mmd_s") : 0.0);
  }
  for (const auto& c : result.one_sided)
    out += fmt::format("class {} left out: {} real and {} generated sequences (on one side only)\n",
                       c.label, c.n_real, c.n_generated);
  return out;
}

nlohmann::ordered_json MmdRunJson(const MmdRun& run, const MmdOptions& options) {
  nlohmann::ordered_json out = MmdJson(run.result, options);
  const MmdInputs& in = run.inputs;
  if (out.contains("classes"))
    for (auto& c : out["classes"]) {
      const int64_t label = c["label"].get<int64_t>();
      if (label >= 0 && label < static_cast<int64_t>(in.class_names.size()))
        c["name"] = in.class_names[label];
    }
  nlohmann::ordered_json inputs;
  inputs["real"] = in.real;
  inputs["generated"] = in.generated;
  inputs["prepared"] = in.prepared;
  if (in.prepared) {
    inputs["length_policy"] = in.length_policy;
    inputs["actor"] = in.actor;
    inputs["actor_slots"] = in.actor_slots;
  }
  if (!in.class_table.empty()) inputs["class_table"] = in.class_table;
  out["inputs"] = inputs;
  return out;
}

std::string MmdRunText(const MmdRun& run, const MmdOptions& options) {
  std::string out = MmdText(run.result, options);
  const MmdInputs& in = run.inputs;
  out += fmt::format("real {}\ngenerated {}\n", in.real, in.generated);
  if (in.prepared)
    out += fmt::format("brought to T = {} by {}; actor {} ({} slot{})\n", run.result.frames,
                       in.length_policy, in.actor, in.actor_slots, in.actor_slots == 1 ? "" : "s");
  if (!in.class_names.empty() && !run.result.classes.empty()) {
    out += "classes:";
    for (const ClassMmd& c : run.result.classes)
      if (c.label >= 0 && c.label < static_cast<int64_t>(in.class_names.size()))
        out += fmt::format(" {}={}", c.label, in.class_names[c.label]);
    out += "\n";
  }
  return out;
}

nlohmann::ordered_json FrechetJson(const FrechetResult& result, const GaussianStats& real,
                                   const GaussianStats& generated) {
  nlohmann::ordered_json out;
  out["fid"] = Finite(result.fid, "fid");
  out["n_real"] = real.count;
  out["n_generated"] = generated.count;
  out["dim"] = real.mu.size();
  out["mean_term"] = Finite(result.mean_term, "mean_term");
  out["trace_sqrt"] = Finite(result.trace_sqrt, "trace_sqrt");
  out["eps_retry"] = result.eps_retry;
  out["imaginary"] = Finite(result.imaginary, "imaginary");
  out["clamped_at_zero"] = result.clamped;
  out["raw_fid"] = Finite(result.raw_fid, "raw_fid");
  out["route"] = "symmetric_eigen";
  return out;
}

std::string FrechetText(const FrechetResult& result, const GaussianStats& real,
                        const GaussianStats& generated) {
  std::string out = fmt::format("FID  {:.6g}\n", Finite(result.fid, "fid"));
  out += fmt::format("D {}; N real {}, generated {} (0: saved statistics); |mu1-mu2|^2 {:.6g}\n",
                     real.mu.size(), real.count, generated.count, result.mean_term);
  if (result.eps_retry) out += "note: needed the eps * I retry (singular product)\n";
  if (result.clamped)
    out += fmt::format("note: the formula gave {:.3g} (rounding of a zero distance); reported as 0\n",
                       result.raw_fid);
  return out;
}

nlohmann::ordered_json DiversityJson(const DiversityResult& result,
                                     const DiversityOptions& options) {
  nlohmann::ordered_json out;
  out["diversity"] = Finite(result.diversity, "diversity");
  out["multimodality"] = Finite(result.multimodality, "multimodality");
  out["n"] = result.n;
  out["num_classes"] = result.num_classes;
  out["classes_scored"] = result.classes_scored;
  out["absent_classes"] = result.absent_classes;
  out["self_pairs"] = result.self_pairs;
  out["seed"] = options.seed;
  out["diversity_pairs"] = options.diversity_pairs;
  out["multimodality_pairs"] = options.multimodality_pairs;
  out["rng"] = "numpy_legacy_randomstate";
  return out;
}

std::string DiversityText(const DiversityResult& result, const DiversityOptions& options) {
  std::string out = fmt::format("diversity      {:.6g}\n", Finite(result.diversity, "diversity"));
  out += fmt::format("multimodality  {:.6g}\n", Finite(result.multimodality, "multimodality"));
  out += fmt::format("N {}, {} classes; seed {} (NumPy RandomState); {} pairs, {} per class\n",
                     result.n, result.num_classes, options.seed, options.diversity_pairs,
                     options.multimodality_pairs);
  if (!result.absent_classes.empty()) {
    std::string absent;
    for (const int64_t c : result.absent_classes) absent += (absent.empty() ? "" : ", ") + std::to_string(c);
    out += fmt::format("multimodality over the {} classes present; no sample of class {}\n",
                       result.classes_scored, absent);
  }
  if (result.self_pairs > 0)
    out += fmt::format("{} multimodality pair(s) drew one sample twice (a class of one sample)\n",
                       result.self_pairs);
  return out;
}

nlohmann::ordered_json IntervalJson(const Interval& interval) {
  nlohmann::ordered_json out;
  out["mean"] = Finite(interval.mean, "mean");
  out["half_width"] = Finite(interval.half_width, "half_width");
  out["sigma"] = Finite(interval.sigma, "sigma");
  out["count"] = interval.count;
  out["rule"] = IntervalRuleName(interval.rule);
  return out;
}

}  // namespace dsag::metrics
