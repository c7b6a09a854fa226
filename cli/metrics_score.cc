#include "cli/metrics_score.h"

#include <fmt/core.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>

#include "cli/common.h"
#include "cli/output_guard.h"
#include "core/checksum.h"
#include "core/error.h"
#include "formats/npy.h"
#include "formats/split.h"
#include "metrics/saved_real.h"
#ifdef DSAG_WITH_TORCH
#include "classifier/checkpoint.h"
#include "classifier/extractor.h"
#include "classifier/train.h"
#include "render/chart.h"
#include "render/renderer.h"
#endif

namespace dsag::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

nlohmann::json ReadJsonFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw core::InputError(path, "", "cannot be opened for reading");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw core::InputError(path, "", std::string("is not JSON: ") + e.what());
  }
}

#ifdef DSAG_WITH_TORCH
std::string Hex(uint64_t h) { return fmt::format("{:016x}", h); }

// The user's cache folder: $XDG_CACHE_HOME/dsag, else ~/.cache/dsag; "" when neither is set.
std::string DefaultCacheDir() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/dsag";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/dsag";
  return "";
}

// The built-in classifier (--classifier) or a TorchScript module
// (--extractor): `info` holds the classes, skeleton and transform either way.
struct Extractor {
  classifier::LoadedClassifier clf;
  std::optional<classifier::ScriptExtractor> script;
  std::string path, checksum;
  const classifier::ClassifierInfo& info() const { return script ? script->info() : clf.info; }
};

Extractor LoadExtractor(const std::string& path, bool torchscript) {
  Extractor e;
  e.path = path;
  if (torchscript)
    e.script.emplace(classifier::ScriptExtractor::Load(path));
  else
    e.clf = classifier::LoadClassifier(path);
  const std::vector<uint8_t> weights = formats::ReadFileBytes(path);
  const std::vector<uint8_t> sidecar = formats::ReadFileBytes(classifier::SidecarPath(path));
  e.checksum = core::FnvText(core::Fnv1a64(
      core::Fnv1a64(core::kFnvOffset, weights.data(), weights.size()), sidecar.data(), sidecar.size()));
  return e;
}

// Features, logits and targets of `side` from the classifier, through the
// cache when `cache_file` is not empty.
void AttachFeatures(Extractor& e, const formats::MotionSet& set, const std::string& cache_file,
                    const std::string& cache_key, metrics::ScoreSide* side, bool* cache_hit) {
  const std::vector<int> class_of_label = classifier::MatchClasses(e.info(), set, e.path);
  side->target.resize(side->n);
  for (int64_t i = 0; i < side->n; ++i) side->target[i] = class_of_label[set.label(i)];
  // A TorchScript module's width is known once it ran (or from its sidecar).
  side->feature_dim = e.info().spec.FeatureDim() > 0 ? e.info().spec.FeatureDim() : -1;
  side->num_logits = static_cast<int>(e.info().class_names.size());
  *cache_hit = false;
  if (!cache_file.empty() && fs::exists(cache_file)) {
    try {
      const formats::NpzArchive a = formats::ReadNpz(cache_file);
      if (a.count("key") && a.at("key").ToStrings() == std::vector<std::string>{cache_key} &&
          a.count("features") && a.count("logits") &&
          a.at("features").shape.size() == 2 && a.at("features").shape[0] == side->n &&
          (side->feature_dim < 0 || a.at("features").shape[1] == side->feature_dim) &&
          a.at("logits").shape == std::vector<int64_t>{side->n, side->num_logits}) {
        side->feature_dim = a.at("features").shape[1];
        side->features = a.at("features").ToFloat();
        side->logits = a.at("logits").ToFloat();
        *cache_hit = true;
        return;
      }
      spdlog::warn("{}: holds another key; computing the features (the file is kept)", cache_file);
    } catch (const core::InputError& err) {
      spdlog::warn("cache {} unreadable ({}); computing the features", cache_file, err.what());
    }
  }
  const classifier::Inference inf = e.script ? e.script->Run(set)
                                             : classifier::RunInference(*e.clf.model, e.clf.info.transform,
                                                                        set, class_of_label);
  side->feature_dim = inf.dim;
  side->features = inf.features;
  side->logits = inf.logits;
  if (cache_file.empty() || fs::exists(cache_file)) return;  // never overwrite another key
  try {
    std::error_code ec;
    fs::create_directories(fs::path(cache_file).parent_path(), ec);
    formats::NpzArchive a;
    a["key"] = formats::NpyArray::FromStrings({1}, {cache_key});
    a["features"] = formats::NpyArray::FromFloat({side->n, side->feature_dim}, side->features);
    a["logits"] = formats::NpyArray::FromFloat({side->n, side->num_logits}, side->logits);
    formats::WriteNpz(cache_file, a, /*compressed=*/false);
  } catch (const std::exception& err) {
    spdlog::warn("could not write the feature cache {}: {}", cache_file, err.what());
  }
}

void WritePerClassFid(const std::string& path, const ordered_json& current,
                      const nlohmann::json* baseline) {
  std::vector<std::pair<double, std::string>> rows;
  std::map<std::string, double> base;
  if (baseline && baseline->contains("classes"))
    for (const auto& c : (*baseline)["classes"])
      if (c.contains("fid") && c["fid"].is_number() && c.contains("name") && c["name"].is_string())
        base[c["name"].get<std::string>()] = c["fid"].get<double>();
  for (const auto& c : current.at("classes"))
    if (c.at("fid").is_number())
      rows.emplace_back(c["fid"].get<double>(), c["name"].get<std::string>());
  if (rows.empty()) return;
  std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) {
    return a.first > b.first || (a.first == b.first && a.second < b.second);
  });
  std::vector<std::string> names;
  render::BarSeries now{"this run", {}}, before{"baseline", {}};
  for (const auto& [fid, name] : rows) {
    names.push_back(name);
    now.values.push_back(fid);
    before.values.push_back(base.count(name) ? base[name] : std::nan(""));
  }
  render::ChartOptions chart;
  chart.title = fmt::format("per-class FID ({} classes, sorted)", names.size());
  chart.y_label = "FID";
  chart.width = std::max(800, (baseline ? 36 : 24) * static_cast<int>(names.size()) + 160);
  std::vector<render::BarSeries> series = {now};
  if (!base.empty()) series.push_back(before);
  render::WriteImage(path, render::GroupedBarChart(names, series, chart));
}
#endif


// What an independent recomputation needs (tests/cli/score_reference.py).
void DumpForAudit(const std::string& dir, const metrics::ScoreSide& real,
                  const metrics::ScoreSide& gen, const metrics::ScoreResult& r) {
  MakeOutputFolder(dir, "--dump");
  const fs::path d(dir);
  auto ints = [](const std::vector<int>& v) { return std::vector<int64_t>(v.begin(), v.end()); };
  for (const auto* side : {&real, &gen}) {
    const std::string p = side == &real ? "real_" : "generated_";
    formats::WriteNpy((d / (p + "joints.npy")).string(),
                      formats::NpyArray::FromFloat({side->n, side->frames, side->dim}, side->joints));
    formats::WriteNpy((d / (p + "classes.npy")).string(),
                      formats::NpyArray::FromInt64({side->n}, ints(side->classes)));
    if (side->features.empty()) continue;
    formats::WriteNpy((d / (p + "features.npy")).string(),
                      formats::NpyArray::FromFloat({side->n, side->feature_dim}, side->features));
    formats::WriteNpy((d / (p + "logits.npy")).string(),
                      formats::NpyArray::FromFloat({side->n, side->num_logits}, side->logits));
    formats::WriteNpy((d / (p + "target.npy")).string(),
                      formats::NpyArray::FromInt64({side->n}, ints(side->target)));
  }
  formats::NpzArchive draws;
  const auto n = [](const std::vector<int64_t>& v) { return static_cast<int64_t>(v.size()); };
  draws["real_scored"] = formats::NpyArray::FromInt64({n(r.real_scored)}, r.real_scored);
  for (size_t k = 0; k < r.draws.size(); ++k) {
    const auto& x = r.draws[k];
    draws["generated_" + std::to_string(k)] = formats::NpyArray::FromInt64({n(x.generated)}, x.generated);
    draws["mmd_generated_" + std::to_string(k)] =
        formats::NpyArray::FromInt64({n(x.mmd_generated)}, x.mmd_generated);
    draws["mmd_real_" + std::to_string(k)] = formats::NpyArray::FromInt64({n(x.mmd_real)}, x.mmd_real);
  }
  formats::WriteNpz((d / "draws.npz").string(), draws, /*compressed=*/true);
}

// Refuses, before any work, an --out that is a file, and any output that is
// one of the inputs (e.g. --out run1 --baseline run1/metrics.json).
void CheckOutputs(const ScoreCommand& c) {
  std::error_code ec;
  if (fs::exists(c.out, ec) && !fs::is_directory(c.out, ec))
    throw core::UsageError("--out " + c.out + ": is a file, not a folder");
  const std::vector<std::string> inputs = {c.real.path,       c.real.labels,      c.real.lengths,
                                           c.generated.path,  c.generated.labels, c.generated.lengths,
                                           c.classifier,      c.extractor,        c.baseline};
  std::vector<std::string> outputs;
  for (const char* f : {"metrics.json", "metrics.md", "metrics.csv", "per_class.csv",
                        "per_class_fid.png", "comparison.md"})
    outputs.push_back((fs::path(c.out) / f).string());
  if (!c.save_real.empty()) outputs.push_back(c.save_real);
  for (const std::string& o : outputs)
    for (const std::string& i : inputs)
      if (!i.empty() && fs::exists(o, ec) && fs::equivalent(o, i, ec))
        throw core::UsageError("output " + o + " is the input " + i +
                               ": choose another --out (inputs are never overwritten)");
}

std::string RunFolderOrFile(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return (fs::path(path) / "metrics.json").string();
  return path;
}

ordered_json SetJson(const formats::MotionSet& s, const metrics::ScoreSide& p,
                     const formats::MotionSpec& spec) {
  ordered_json j;
  j["path"] = s.path();
  j["split"] = spec.split.name.empty() ? ordered_json(nullptr) : ordered_json(spec.split.ToString());
  j["labels"] = spec.labels.empty() ? ordered_json(nullptr) : ordered_json(spec.labels);
  j["lengths"] = spec.lengths.empty() ? ordered_json(nullptr) : ordered_json(spec.lengths);
  j["source"] = s.source_kind();
  j["sequences"] = s.size();
  j["topology"] = s.has_skeleton() ? ordered_json(s.skeleton().Id()) : ordered_json(nullptr);
  j["actors"] = s.actors();
  j["content_checksum"] = s.ContentChecksum();
  j["joints_checksum"] = p.raw_checksum;
  j["canonical"] = CanonicalJson(s.canonical());
  return j;
}

}  // namespace

double ParseTolerance(const std::string& text) {
  std::string t = text;
  double scale = 1.0;
  if (!t.empty() && t.back() == '%') {
    t.pop_back();
    scale = 0.01;
  }
  try {
    size_t used = 0;
    const double v = std::stod(t, &used) * scale;
    if (used == t.size() && std::isfinite(v) && v >= 0) return v;
  } catch (const std::exception&) {
  }
  throw core::UsageError("--tolerance '" + text + "': expected a fraction (0.05) or a percentage (5%)");
}

int RunScore(const ScoreCommand& c) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  metrics::ScoreOptions o = c.options;
  o.preset_name = c.preset;
  o.ApplyPreset(c.per_class);
  o.mmd_variant = metrics::ParseMmdVariant(c.mmd_variant);
  if (!c.length.empty() && c.length != "pad" && c.length != "resample")
    throw core::UsageError("--length '" + c.length + "': expected pad or resample");
  o.length = c.length == "resample" ? metrics::LengthPolicy::kResample : metrics::LengthPolicy::kPadLast;
  o.interval = metrics::ParseIntervalRule(c.interval);
  if (const std::string e = o.Check(); !e.empty()) throw core::UsageError(e);
  if (c.out.empty()) throw core::UsageError("--out must name the folder for the reports");
  CheckOutputs(c);
  if (!c.classifier.empty() && !c.extractor.empty())
    throw core::UsageError("give one of --classifier (dsag's) and --extractor (a TorchScript module)");
  // The feature extractor, either kind; messages name the option given.
  const std::string model = c.classifier.empty() ? c.extractor : c.classifier;
  const std::string model_option = c.classifier.empty() ? "--extractor" : "--classifier";
  std::vector<GuardedOutput> outputs = {{c.out, "--out", /*folder=*/true}};
  if (!c.save_real.empty()) outputs.push_back({c.save_real, "--save-real"});
  if (!c.dump.empty()) outputs.push_back({c.dump, "--dump", /*folder=*/true});
  const OutputGuard guard(outputs, {{c.real.path, "--real"},
                                    {c.real.labels, "--labels-real"},
                                    {c.real.lengths, "--lengths-real"},
                                    {c.generated.path, "--generated"},
                                    {c.generated.labels, "--labels-generated"},
                                    {c.generated.lengths, "--lengths"},
                                    {c.classifier, "--classifier"},
                                    {c.extractor, "--extractor"},
                                    {c.baseline, "--baseline"}});
  if (!c.save_real.empty() && fs::exists(c.save_real))
    throw core::InputError(c.save_real, "", "exists; --save-real never overwrites (remove it first)");
  metrics::GateOptions gate;
  gate.tolerance = c.tolerance;
  gate.tolerance_abs = c.tolerance_abs;
  nlohmann::json baseline;
  if (!c.baseline.empty()) baseline = ReadJsonFile(c.baseline);  // fail before the work

  formats::MotionSpec real_spec = c.real, gen_spec = c.generated;
  real_spec.role = "--real";
  gen_spec.role = "--generated";
  if (!c.real_split.empty()) real_spec.split = formats::ParseSplit(c.real_split);
  const bool saved = metrics::IsSavedReal(real_spec.path);
  if (saved && (!real_spec.split.name.empty() || !real_spec.labels.empty()))
    throw core::UsageError("--real " + real_spec.path +
                           " was written by --save-real: it is one split already, give no "
                           "--split or --labels-real with it");
  if (!saved && formats::DetectMotionFile(real_spec.path) == formats::MotionFileKind::kDataset &&
      real_spec.split.name.empty())
    throw core::UsageError("--real " + real_spec.path +
                           " is a dataset: name the split to score against, e.g. --split xsub:test");
  std::optional<formats::MotionSet> real_set;
  metrics::RealSide real;
  if (saved) {
    real = metrics::ReadSavedReal(real_spec.path);
    const std::string want = c.length.empty() ? "" : c.length == "pad" ? "pad_last" : "resample_linear";
    if (!want.empty() && want != real.saved_length)
      throw core::UsageError("--length " + c.length + ": " + real_spec.path + " was saved with " +
                             real.saved_length);
    o.length = real.saved_length == "resample_linear" ? metrics::LengthPolicy::kResample
                                                      : metrics::LengthPolicy::kPadLast;
  } else {
    real_set.emplace(formats::MotionSet::Open(real_spec));
  }
  formats::MotionSet generated = formats::MotionSet::Open(gen_spec);
  // NumPy joints to metres with y up, as the datasets are (docs/CLI.md).
  if (real_set) ApplyCanonical(&*real_set, c.canonical);
  ApplyCanonical(&generated, c.canonical);
  if (generated.is_dataset() && generated.source_kind() != "generated")
    spdlog::warn("{}: its provenance says source '{}', not 'generated'", generated.path(),
                 generated.source_kind());
  if (const int R = generated.generated_replications(); R > 1) {
    if (c.repeats_given && o.repeats != R)
      throw core::UsageError(fmt::format("--repeats {}: {} holds {} replications (dsag generate "
                                         "--replications {}); give --repeats {} or leave it out",
                                         o.repeats, generated.path(), R, R, R));
    o.repeats = R;
  }
  const int real_joints = saved ? static_cast<int>(real.side.dim / 3) : real_set->num_joints();
  if (!saved && real_joints != generated.num_joints())
    throw core::InputError(generated.Describe(), "joints",
                           fmt::format("{} joints per actor, but {} has {}", generated.num_joints(),
                                       real_set->Describe(), real_joints));

#ifdef DSAG_WITH_TORCH
  std::unique_ptr<Extractor> extractor;
  if (!model.empty()) extractor = std::make_unique<Extractor>(LoadExtractor(model, !c.extractor.empty()));
  const std::vector<std::string>* clf_names = extractor ? &extractor->info().class_names : nullptr;
  const std::vector<int>* clf_ids = extractor ? &extractor->info().class_source_ids : nullptr;
  if (extractor) {
    std::vector<const formats::MotionSet*> sets = {&generated};
    if (real_set) sets.push_back(&*real_set);
    for (const formats::MotionSet* s : sets) {
      const core::Skeleton& k = extractor->info().skeleton;
      const std::string have = s->has_skeleton() ? s->skeleton().Id()
                                                 : std::to_string(s->num_joints()) + " joints";
      if (!s->has_skeleton() || s->skeleton().Id() != k.Id())
        throw core::InputError(
            s->Describe(), "skeleton",
            fmt::format("topology {}, but the classifier {} was trained on {} ({} joints): give a "
                        "classifier of this topology, or leave {} out to score MMD alone",
                        have, model, k.Id(), k.num_joints(), model_option));
    }
  }
#else
  if (!model.empty())
    throw core::UsageError(
        model_option + ": this build has no libtorch (built with -DDSAG_WITH_TORCH=OFF); score MMD "
        "alone by leaving " + model_option + " out");
  const std::vector<std::string>* clf_names = nullptr;
  const std::vector<int>* clf_ids = nullptr;
#endif
  if (saved) {
    if (real.has_features != !model.empty())
      throw core::UsageError(
          real.has_features
              ? "--real " + real_spec.path + " holds classifier features: give the same --classifier"
              : "--real " + real_spec.path + " was saved without a classifier: leave --classifier out");
#ifdef DSAG_WITH_TORCH
    if (extractor && extractor->checksum != real.saved_classifier)
      throw core::InputError(real_spec.path, "classifier_checksum",
                             "its features come from classifier " + real.saved_classifier +
                                 ", not " + model + " (" + extractor->checksum + ")");
#endif
    if (!generated.has_class_table())
      generated.AdoptClassTable(real.class_names, real.class_source_ids, real.describe);
  } else {
    real.table_from = metrics::ResolveClassTables(&*real_set, &generated, clf_names, clf_ids, model);
    real.describe = real_set->Describe();
    real.class_names = real_set->class_names();
    real.class_source_ids = real_set->class_source_ids();
    real.topology = real_set->has_skeleton() ? real_set->skeleton().Id() : "";
  }
  const std::vector<std::string>& table = real.class_names;
  const std::vector<int> gen_map = metrics::MapClasses(
      generated.class_names(), generated.class_source_ids(), table, real.class_source_ids);

  int64_t frames = o.frames > 0 ? o.frames : generated.max_frames();
  int actors = generated.actors();
  if (saved) {
    if (o.frames > 0 && o.frames != real.side.frames)
      throw core::UsageError(fmt::format("--frames {}: {} was saved at T={}", o.frames,
                                         real_spec.path, real.side.frames));
    frames = real.side.frames;
    if (real.side.dim % (3 * generated.num_joints()) != 0)
      throw core::InputError(generated.Describe(), "joints",
                             fmt::format("{} joints per actor do not divide the saved {} values "
                                         "per frame", generated.num_joints(), real.side.dim));
    actors = static_cast<int>(real.side.dim / (3 * generated.num_joints()));
    if (!real.topology.empty() && generated.has_skeleton() && generated.skeleton().Id() != real.topology)
      throw core::InputError(generated.Describe(), "skeleton",
                             "topology " + generated.skeleton().Id() + ", the saved real side " +
                                 real.topology);
  }
  o.frames = static_cast<int>(frames);
  if (!saved) {
    std::vector<int> real_map(table.size());
    for (size_t k = 0; k < table.size(); ++k) real_map[k] = static_cast<int>(k);
    real.side = metrics::PrepareSide(*real_set, frames, actors, o.length, real_map, real.describe);
  }
  metrics::ScoreSide gen_side =
      metrics::PrepareSide(generated, frames, actors, o.length, gen_map, generated.Describe());
  metrics::CheckUnits(real.side, gen_side);
  const double seconds_read = std::chrono::duration<double>(Clock::now() - start).count();

  ordered_json classifier_json = nullptr;
  bool cache_hit = false;
  std::string cache_file, classifier_checksum;
  double seconds_features = 0;
#ifdef DSAG_WITH_TORCH
  if (extractor) {
    const auto t0 = Clock::now();
    classifier_checksum = extractor->checksum;
    if (!saved) {
      // v2: a NumPy set's all-zero actor slot became an absent actor.
      const std::string key = "dsag real features v2\nreal " + real.describe + "\ncontent " +
                              real_set->ContentChecksum() + "\njoints " + real.side.raw_checksum +
                              "\nclassifier " + extractor->checksum + "\n";
      const std::string dir = c.no_cache ? "" : c.cache.empty() ? DefaultCacheDir() : c.cache;
      if (!dir.empty())
        cache_file = (fs::path(dir) / "real-features" /
                      (Hex(core::Fnv1a64(core::kFnvOffset, key.data(), key.size())) + ".npz"))
                         .string();
      AttachFeatures(*extractor, *real_set, cache_file, key, &real.side, &cache_hit);
    }
    bool unused = false;
    AttachFeatures(*extractor, generated, "", "", &gen_side, &unused);
    classifier_json = extractor->script ? extractor->script->Json() : classifier::ToJson(extractor->clf.info);
    classifier_json["path"] = model;
    classifier_json["checksum"] = extractor->checksum;
    seconds_features = std::chrono::duration<double>(Clock::now() - t0).count();
  }
#endif

  o.keep_draws = !c.dump.empty();
  const metrics::ScoreResult result = metrics::Score(real.side, gen_side, table, o);
  if (!c.dump.empty()) DumpForAudit(c.dump, real.side, gen_side, result);

  ordered_json inputs;
  if (!saved) real.json = SetJson(*real_set, real.side, real_spec);
  inputs["real"] = real.json;
  if (saved) inputs["real"]["saved_as"] = real_spec.path;
  inputs["generated"] = SetJson(generated, gen_side, gen_spec);
  inputs["class_table_from"] = real.table_from;
  inputs["class_names"] = table;
  inputs["class_source_ids"] = real.class_source_ids;
  inputs["command_line"] = c.command_line;
  ordered_json j = metrics::ScoreJson(result, o, table, inputs, classifier_json, DsagVersion(),
                                      /*with_timings=*/true);
  j["timings"]["read_s"] = seconds_read;
  j["timings"]["features_s"] = seconds_features;
  j["timings"]["feature_cache"] = cache_file.empty() ? ordered_json(nullptr)
                                                     : ordered_json(cache_hit ? "hit" : "miss");
  j["timings"]["total_s"] = std::chrono::duration<double>(Clock::now() - start).count();

  MakeOutputFolder(c.out, "--out");
  const fs::path out(c.out);
  formats::WriteFileAtomic((out / "metrics.json").string(), j.dump(2) + "\n");
  formats::WriteFileAtomic((out / "metrics.md").string(), metrics::ScoreMarkdown(j));
  formats::WriteFileAtomic((out / "metrics.csv").string(), metrics::ScoreCsv(j));
  formats::WriteFileAtomic((out / "per_class.csv").string(), metrics::PerClassCsv(j));
  if (!c.save_real.empty())
    metrics::WriteSavedReal(c.save_real, real, o, actors, classifier_checksum, result.real_scored,
                            DsagVersion());
#ifdef DSAG_WITH_TORCH
  if (result.with_classifier)
    WritePerClassFid((out / "per_class_fid.png").string(), j,
                     c.baseline.empty() ? nullptr : &baseline);
#endif
  if (!c.quiet)
    std::cerr << "dsag metrics score: " << generated.Describe() << " against " << real.describe
              << "\n"
              << metrics::ScoreText(j);
  int exit_code = kExitOk;
  if (!c.baseline.empty()) {
    const metrics::GateResult g = metrics::CompareToBaseline(j, baseline, gate, c.baseline);
    const std::string md = metrics::GateMarkdown(g, gate, c.baseline);
    formats::WriteFileAtomic((out / "comparison.md").string(), md);
    if (const char* step = std::getenv("GITHUB_STEP_SUMMARY"); step && *step) {
      std::ofstream s(step, std::ios::app);
      s << metrics::ScoreMarkdown(j) << "\n" << md;
    }
    if (!c.quiet || g.regressed)
      std::cerr << (g.regressed ? "regression against " : "no regression against ")
                << c.baseline << " (comparison.md)\n";
    if (g.regressed) exit_code = kExitRegression;
  }
  if (c.json) {
    ordered_json s;
    s["summary"] = j["summary"];
    s["real_accuracy"] = j["real_accuracy"];
    s["protocol"] = j["protocol"];
    s["out"] = c.out;
    s["regressed"] = exit_code == kExitRegression;
    PrintJson(s);
  }
  return exit_code;
}

int RunTable(const TableCommand& c) {
  if (c.runs.empty()) throw core::UsageError("give at least one metrics.json (or run folder)");
  metrics::TableFormat format;
  if (c.format == "markdown")
    format = metrics::TableFormat::kMarkdown;
  else if (c.format == "latex")
    format = metrics::TableFormat::kLatex;
  else if (c.format == "csv")
    format = metrics::TableFormat::kCsv;
  else
    throw core::UsageError("--format '" + c.format + "': expected markdown, latex or csv");
  std::vector<nlohmann::json> runs;
  std::vector<std::string> names;
  for (const std::string& r : c.runs) {
    const std::string path = RunFolderOrFile(r);
    nlohmann::json j = ReadJsonFile(path);
    if (!j.is_object() || j.value("format", "") != "dsag-metrics" || !j.contains("summary") ||
        !j["summary"].is_object())
      throw core::InputError(path, "format", "expected a metrics.json written by dsag metrics score");
    runs.push_back(std::move(j));
    const fs::path p(path);
    names.push_back(p.filename() == "metrics.json" && p.has_parent_path()
                        ? p.parent_path().filename().string()
                        : p.stem().string());
  }
  std::cout << metrics::MetricsTable(runs, names, format);
  if (format == metrics::TableFormat::kCsv) return kExitOk;
  bool same = true;
  for (const auto& r : runs) same = same && metrics::ProtocolLine(r) == metrics::ProtocolLine(runs[0]);
  const std::string comment = format == metrics::TableFormat::kLatex ? "% " : "";
  if (same) {
    std::cout << "\n" << comment << metrics::ProtocolLine(runs[0]) << "\n";
  } else {
    std::cout << "\n" << comment << "the runs used different protocols:\n";
    for (size_t i = 0; i < runs.size(); ++i)
      std::cout << comment << "- " << names[i] << ": " << metrics::ProtocolLine(runs[i]) << "\n";
  }
  return kExitOk;
}

}  // namespace dsag::cli
