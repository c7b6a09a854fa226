// dsag demo: the chain on the built-in synthetic corpus, in a minute or two on
// a laptop CPU. Each step calls one library; the command only sequences them
// and writes DIR/report.json. Steps grow as capabilities land:
//   1 synth corpus (ExPose or VIBE layout) + truth.h5      prep/synth.h
//   2 validate truth.h5                                     formats/dataset.h
//   3 summary per class and split                           formats/dataset_summary.h
//   4 prep: the corpus's estimator files -> tracked,         prep/pipeline.h
//     filtered (the release's front-facing rule), refined dataset.h5
//   5 compare dataset.h5 with the truth                     prep/compare.h
//   6 MMD-A / MMD-S of one half of each class vs the other  metrics/
//     (the "real vs real" floor any generator is judged against)
//   7 contact sheets and a video of a few sequences          render/
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "core/error.h"
#include "core/version.h"
#include "formats/config.h"
#include "formats/dataset_summary.h"
#include "formats/npy.h"
#include "metrics/arrays.h"
#include "metrics/mmd.h"
#include "prep/compare.h"
#include "prep/default_config.h"
#include "prep/pipeline.h"
#include "prep/synth.h"
#include "render/renderer.h"

namespace dsag::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// Step 4: the k-th sequence of a class goes to half k % 2; equal counts per
// class on both sides (the dsag estimator pairs rows), T frames resampled.
nlohmann::ordered_json HalfVsHalfMmd(const core::Dataset& truth, int64_t frames) {
  std::vector<core::Sequence> a, b;
  std::vector<int64_t> la, lb;
  std::vector<int> seen(truth.class_names.size(), 0);
  for (const auto& q : truth.sequences) {
    const int k = seen[q.label]++;
    (k % 2 ? b : a).push_back(q);
    (k % 2 ? lb : la).push_back(q.label);
  }
  while (a.size() > b.size()) a.pop_back(), la.pop_back();  // Odd counts: drop the extra.
  const int J = truth.skeleton.num_joints();
  const auto policy = metrics::LengthPolicy::kResample;
  const auto xa = metrics::MotionArrayFromSequences(a, J, frames, 2, policy, "truth half A");
  const auto xb = metrics::MotionArrayFromSequences(b, J, frames, 2, policy, "truth half B");
  nlohmann::ordered_json out = {{"sequences_per_side", xa.n},
                                {"frames", frames},
                                {"length_policy", metrics::LengthPolicyName(policy)}};
  // sagcn's unbiased estimate needs two sequences of every class per side.
  std::vector<int> per_class(truth.class_names.size(), 0);
  for (int64_t l : lb) ++per_class[l];
  const bool sagcn_ok = *std::min_element(per_class.begin(), per_class.end()) >= 2;
  if (!sagcn_ok) out["sagcn"] = "skipped: needs --per-class 4 or more";
  for (auto variant : {metrics::MmdVariant::kDsag, metrics::MmdVariant::kSagcn}) {
    if (variant == metrics::MmdVariant::kSagcn && !sagcn_ok) continue;
    metrics::MmdOptions o;
    o.variant = variant;
    const bool labelled = variant == metrics::MmdVariant::kSagcn;
    const auto r = metrics::ComputeMmd(xa.View(), xb.View(), labelled ? la : std::vector<int64_t>{},
                                       labelled ? lb : std::vector<int64_t>{}, o);
    out[metrics::MmdVariantName(variant)] = {{"mmd_a", r.mmd_a}, {"mmd_s", r.mmd_s}};
  }
  return out;
}

// Step 5: a contact sheet of the first sequence of the first few classes and
// an MP4 of the first two-actor sequence (or the first one).
std::vector<std::string> RenderExamples(const formats::DatasetReader& reader, const fs::path& dir,
                                        int classes) {
  fs::create_directories(dir);
  std::vector<std::string> written;
  std::vector<bool> done(reader.class_names().size(), false);
  int64_t video = -1;
  for (int64_t i = 0; i < reader.num_sequences(); ++i) {
    const auto& meta = reader.metadata()[i];
    if (video < 0 && meta.actors.size() > 1) video = i;
    if (meta.label >= classes || done[meta.label]) continue;
    done[meta.label] = true;
    const core::Sequence q = reader.ReadSequence(i);
    render::SequenceRenderer r(reader.skeleton(), q, {},
                               reader.class_names()[q.label] + "  " + q.name);
    written.push_back((dir / (q.name + ".png")).string());
    render::WriteImage(written.back(), r.ContactSheet(8, 4));
  }
  const core::Sequence q = reader.ReadSequence(video < 0 ? 0 : video);
  render::SequenceRenderer r(reader.skeleton(), q, {},
                             reader.class_names()[q.label] + "  " + q.name);
  written.push_back((dir / (q.name + ".mp4")).string());
  render::WriteVideo(written.back(), {&r}, q.fps);
  return written;
}

}  // namespace

int RunDemo(int argc, char** argv) {
  CLI::App app("Run the chain on a built-in synthetic corpus", "dsag demo");
  CommonOptions common;
  std::string out = "demo-out", format = "expose";
  prep::SynthOptions synth;
  synth.corpus.classes = 8;
  synth.corpus.per_class = 6;
  bool force = false;
  AddCommonOptions(&app, &common);
  app.add_option("--out", out, "Output folder");
  app.add_option("--format", format, "Estimator layout of the corpus")
      ->check(CLI::IsMember({"expose", "vibe"}));
  app.add_option("--classes", synth.corpus.classes, "Action classes")->check(CLI::Range(2, 120));
  app.add_option("--per-class", synth.corpus.per_class, "Sequences per class")
      ->check(CLI::Range(2, 1000));
  app.add_option("--seed", synth.corpus.seed, "Random seed")->check(CLI::NonNegativeNumber);
  app.add_flag("--force", force, "Replace a previous demo in --out");
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    const auto start = Clock::now();
    const fs::path dir(out);
    if (fs::exists(dir) && !fs::is_empty(dir) && !force && !fs::exists(dir / "report.json"))
      throw core::UsageError(out + " is not empty and holds no earlier demo; use --force");
    nlohmann::ordered_json report = {{"dsag", core::Version()}, {"threads", runtime.threads()}};

    auto t = Clock::now();
    spdlog::info("[1/7] synth: {} classes x {} sequences, {} layout", synth.corpus.classes,
                 synth.corpus.per_class, format);
    const auto s = prep::WriteSynthCorpus(synth, prep::ParseSynthFormat(format),
                                          (dir / "corpus").string(), /*force=*/true,
                                          core::MakeProvenance("synth", CommandLine(argc, argv)));
    report["synth"] = {{"sequences", s.sequences},   {"frames", s.frames},
                       {"detections", s.detections}, {"files", s.files},
                       {"bytes", s.bytes},           {"seconds", Since(t)}};

    const std::string truth = (dir / "corpus" / "truth.h5").string();
    spdlog::info("[2/7] validate {}", truth);
    const auto v = formats::ValidateDataset(truth);
    report["validate"] = {{"ok", v.ok}, {"problems", v.problems}};
    if (!v.ok) throw core::InputError(truth, "", v.Summary());

    spdlog::info("[3/7] inspect");
    const formats::DatasetReader reader(truth);
    std::cout << formats::FormatSummary(formats::Summarize(reader)) << "\n";

    t = Clock::now();
    spdlog::info("[4/7] prep: track, filter, refine the {} files", format);
    prep::PrepOptions prep_options;
    formats::ConfigBinder binder;
    prep_options.Bind(&binder);
    binder.LoadString(prep::DefaultPrepConfig(), "built-in configs/ntu_xpose.yaml");
    prep_options.Finalize("built-in configs/ntu_xpose.yaml");
    prep_options.source = format;
    prep::PrepInput prep_input;
    prep_input.root = (dir / "corpus").string();
    const std::string dataset = (dir / "dataset.h5").string();
    const prep::PrepReport pr =
        prep::RunPrep(prep_input, prep_options, dataset, /*resume=*/false,
                      core::MakeProvenance(format, CommandLine(argc, argv), binder.Dump()));
    nlohmann::ordered_json reasons = nlohmann::ordered_json::object();
    for (const auto& [reason, count] : pr.rejects_by_reason) reasons[reason] = count;
    report["prep"] = {{"videos", pr.videos}, {"sequences", pr.sequences},
                      {"frames", pr.frames}, {"rejects_by_reason", reasons},
                      {"seconds", Since(t)}, {"frames_per_second", pr.frames / Since(t)}};

    t = Clock::now();
    spdlog::info("[5/7] compare dataset.h5 with the truth");
    const prep::CompareReport cr = prep::CompareDatasets(truth, dataset);
    report["compare"] = {{"matched", cr.matched},
                         {"mpjpe_mm", JsonNumber(cr.errors.mpjpe_mm)},
                         {"body_mpjpe_mm", JsonNumber(cr.errors.body_mpjpe_mm)},
                         {"hand_mpjpe_mm", JsonNumber(cr.errors.hand_mpjpe_mm)},
                         {"accel_error_mm", JsonNumber(cr.errors.accel_error_mm)},
                         {"finger_off_axis_deg", JsonNumber(cr.errors.finger_off_axis_deg)},
                         {"actor_assignment_accuracy", cr.actor_assignment_accuracy},
                         {"seconds", Since(t)}};

    t = Clock::now();
    spdlog::info("[6/7] metrics: MMD of one half of each class against the other");
    report["mmd_half_vs_half"] = HalfVsHalfMmd(reader.ReadAll(), 64);
    report["mmd_half_vs_half"]["seconds"] = Since(t);

    t = Clock::now();
    spdlog::info("[7/7] render");
    report["render"] = {{"files", RenderExamples(reader, dir / "render", 4)},
                        {"seconds", Since(t)}};

    report["seconds"] = Since(start);
    const std::string text = report.dump(2) + "\n";
    formats::WriteFileAtomic((dir / "report.json").string(),
                             reinterpret_cast<const uint8_t*>(text.data()), text.size());
    std::cout << text;
    spdlog::info("demo finished in {:.1f} s; report: {}", Since(start),
                 (dir / "report.json").string());
    return kExitOk;
  });
}

}  // namespace dsag::cli
