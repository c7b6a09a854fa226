// dsag demo: the whole chain on the built-in synthetic corpus, in minutes on
// a laptop CPU. Each step calls one library; the command only sequences them
// and writes DIR/report.json:
//   1 synth corpus (ExPose or VIBE layout) + truth.h5      synth/corpus.h
//   2 validate truth.h5                                     formats/dataset.h
//   3 summary per class and split                           formats/dataset_summary.h
//   4 prep: the corpus's estimator files -> tracked,         prep/pipeline.h
//     filtered (the release's front-facing rule), refined dataset.h5
//   5 compare dataset.h5 with the truth                     prep/compare.h
//   6 MMD-A / MMD-S of one half of each class vs the other  metrics/
//     (the "real vs real" floor any generator is judged against)
//   7 classifier (ctrgcn-lite) on the training split        classifier/train.h
//   8 DSAG generator (configs/dsag_tiny.yaml)               model/dsag_train.h
//   9 generate the test split's class counts                model/dsag_train.h
//  10 metrics score: generated vs the test split            cli/metrics_score.h
//  11 pictures: real beside generated per class, a video    render/
// --quick runs 1-6 and the pictures of the real data only.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "classifier/checkpoint.h"
#include "classifier/train.h"
#include "cli/commands.h"
#include "cli/generator.h"
#include "cli/common.h"
#include "cli/output_guard.h"
#include "cli/metrics_score.h"
#include "core/error.h"
#include "core/version.h"
#include "formats/config.h"
#include "formats/dataset_summary.h"
#include "formats/motion_set.h"
#include "formats/npy.h"
#include "formats/split.h"
#include "metrics/arrays.h"
#include "metrics/mmd.h"
#include "prep/compare.h"
#include "prep/default_config.h"
#include "prep/pipeline.h"
#include "synth/corpus.h"
#include "model/builtin_configs.h"
#include "model/dsag_train.h"
#include "render/renderer.h"

#include <cctype>
#include <fstream>
#include <optional>
#include <iterator>
#include <opencv2/core.hpp>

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
  // The biased (dsag) estimate keeps the diagonal k(x, x) = 1 terms: two sets
  // of N distinct sequences score about 2 / N at the small bandwidths however
  // alike they are. This "floor" is the estimator's at this N, not a property
  // of the data; the unbiased sagcn figure above has no such floor.
  out["dsag_estimator_floor_2_over_n"] = 2.0 / static_cast<double>(std::max<int64_t>(xa.n, 1));
  out["note"] =
      "dsag's biased MMD of two sets of N distinct sequences is about 2/N at small bandwidths "
      "(the k(x,x) = 1 terms it keeps): compare it with dsag_estimator_floor_2_over_n and with "
      "the unbiased sagcn figure, and compare generators only at equal N";
  return out;
}

// Frames [offset, offset + n) of `q` (clipped to it): the truth cut to the
// span prep kept of the same video (its filter_start_frame), so the two
// sheets show the same moments.
core::Sequence CropLike(const core::Sequence& q, const core::Sequence& kept) {
  const auto it = kept.columns.find("filter_start_frame");
  const int64_t offset = it == kept.columns.end() ? 0 : static_cast<int64_t>(it->second);
  const int64_t n = std::min<int64_t>(kept.num_frames, q.num_frames - offset);
  if (offset <= 0 || n <= 0) return q;
  core::Sequence out = q;
  out.num_frames = static_cast<int>(n);
  const auto cut = [&](auto& v, size_t per_frame) {
    if (v.size() != static_cast<size_t>(q.num_frames) * per_frame) return;
    v.assign(v.begin() + offset * per_frame, v.begin() + (offset + n) * per_frame);
  };
  for (core::ActorMotion& a : out.actors) {
    const size_t J3 = q.num_frames > 0 ? a.joints.size() / q.num_frames : 0;
    cut(a.joints, J3);
    const size_t R6 = q.num_frames > 0 ? a.rotations_6d.size() / q.num_frames : 0;
    cut(a.rotations_6d, R6);
    cut(a.root, 3);
    cut(a.valid, 1);
  }
  return out;
}

// The pictures of the data path: for the first few classes, a contact sheet
// of the truth's first sequence above prep's output of the same sequence
// (what shows the refinement working; the truth alone where prep rejected
// it), and an MP4 of the first two-actor sequence (or the first), truth
// beside prep.
std::vector<std::string> RenderExamples(const formats::DatasetReader& reader,
                                        const formats::DatasetReader& prepped,
                                        const fs::path& dir, int classes) {
  fs::create_directories(dir);
  std::vector<std::string> written;
  std::vector<bool> done(reader.class_names().size(), false);
  int64_t video = -1;
  const auto title = [](const formats::DatasetReader& r, const core::Sequence& q,
                        const std::string& what) {
    return what + ": " + r.class_names()[q.label] + "  " + q.name;
  };
  // Pass 0 takes sequences prep kept, pass 1 the truth alone for a class it kept none of.
  for (int pass = 0; pass < 2; ++pass)
    for (int64_t i = 0; i < reader.num_sequences(); ++i) {
      const auto& meta = reader.metadata()[i];
      const int64_t p = prepped.IndexOf(meta.name);
      if (video < 0 && meta.actors.size() > 1 && p >= 0) video = i;
      if ((pass == 0) != (p >= 0) || meta.label >= classes || done[meta.label]) continue;
      done[meta.label] = true;
      const std::optional<core::Sequence> kept =
          p >= 0 ? std::optional<core::Sequence>(prepped.ReadSequence(p)) : std::nullopt;
      const core::Sequence q = kept ? CropLike(reader.ReadSequence(i), *kept) : reader.ReadSequence(i);
      render::SequenceRenderer r(reader.skeleton(), q, {}, title(reader, q, "truth"));
      cv::Mat sheet = r.ContactSheet(8, 4);
      if (kept) {
        const core::Sequence& pq = *kept;
        render::SequenceRenderer pr(prepped.skeleton(), pq, {}, title(prepped, pq, "prep"));
        cv::Mat below = pr.ContactSheet(8, 4);
        if (below.cols == sheet.cols) cv::vconcat(sheet, below, sheet);
      }
      written.push_back((dir / (q.name + ".png")).string());
      render::WriteImage(written.back(), sheet);
    }
  const core::Sequence whole = reader.ReadSequence(video < 0 ? 0 : video);
  std::optional<core::Sequence> pq;  // outlives the renderer, which holds a reference
  if (const int64_t p = prepped.IndexOf(whole.name); p >= 0) pq = prepped.ReadSequence(p);
  const core::Sequence q = pq ? CropLike(whole, *pq) : whole;
  render::SequenceRenderer r(reader.skeleton(), q, {}, title(reader, q, "truth"));
  std::vector<const render::SequenceRenderer*> parts = {&r};
  std::optional<render::SequenceRenderer> pr;
  if (pq) {
    pr.emplace(prepped.skeleton(), *pq, render::RenderOptions{}, title(prepped, *pq, "prep"));
    parts.push_back(&*pr);
  }
  written.push_back((dir / (q.name + ".mp4")).string());
  render::WriteVideo(written.back(), parts, q.fps);
  return written;
}

// One picture per class: a contact sheet of the class's first real test
// sequence above one of its first generated sequence.
std::vector<std::string> RealBesideGenerated(const std::string& real_path, const std::string& gen_path,
                                             const fs::path& dir) {
  fs::create_directories(dir);
  const formats::DatasetReader real(real_path), gen(gen_path);
  std::vector<std::string> written;
  for (size_t c = 0; c < gen.class_names().size(); ++c) {
    int64_t ri = -1, gi = -1;
    for (int64_t i = 0; i < real.num_sequences() && ri < 0; ++i)
      if (real.metadata()[i].label == static_cast<int>(c)) ri = i;
    for (int64_t i = 0; i < gen.num_sequences() && gi < 0; ++i)
      if (gen.metadata()[i].label == static_cast<int>(c)) gi = i;
    if (ri < 0 || gi < 0) continue;
    const core::Sequence rq = real.ReadSequence(ri), gq = gen.ReadSequence(gi);
    const std::string name = real.class_names()[c];
    render::SequenceRenderer rr(real.skeleton(), rq, {}, "real: " + name + "  " + rq.name);
    render::SequenceRenderer gr(gen.skeleton(), gq, {}, "generated: " + name + "  " + gq.name);
    cv::Mat sheet;
    cv::vconcat(rr.ContactSheet(8, 4), gr.ContactSheet(8, 4), sheet);
    std::string file = name;
    for (char& ch : file)
      if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
    written.push_back((dir / ("real_vs_generated_" + std::to_string(c) + "_" + file + ".png")).string());
    render::WriteImage(written.back(), sheet);
  }
  return written;
}

}  // namespace

int RunDemo(int argc, char** argv) {
  CLI::App app("Run the chain on a built-in synthetic corpus", "dsag demo");
  CommonOptions common;
  bool json = false;
  std::string out = "demo-out", format = "expose";
  synth::SynthOptions synth;
  synth.corpus.classes = 8;
  synth.corpus.per_class = 6;
  bool force = false, quick = false;
  int classifier_epochs = 40, generator_epochs = 600, generator_restarts = 3;
  AddCommonOptions(&app, &common);
  app.add_flag("--quick", quick, "Only the data path (synth, prep, compare, MMD floor, pictures): seconds");
  app.add_option("--classifier-epochs", classifier_epochs, "Epochs of the classifier")
      ->capture_default_str()->check(CLI::Range(1, 10000));
  app.add_option("--generator-epochs", generator_epochs, "Epochs of the generator")
      ->capture_default_str()->check(CLI::Range(1, 10000));
  app.add_option("--generator-restarts", generator_restarts,
                 "Generator seeds tried for 150 epochs each (up to 3 more while none has left the static-pose "
                 "plateau); the lowest training loss off the plateau trains on (1: none)")
      ->capture_default_str()->check(CLI::Range(1, 100));
  app.add_option("--out", out, "Output folder");
  app.add_flag("--json", json, "Print the report (report.json) on stdout instead of a text summary");
  app.add_option("--format", format, "Estimator layout of the corpus")
      ->check(CLI::IsMember({"expose", "vibe"}));
  // The defaults differ with --quick, so the help states both instead of
  // printing the --quick ones as if they were every run's.
  app.add_option("--classes", synth.corpus.classes, "Action classes (default 6; with --quick 8)")
      ->default_str("")
      ->check(CLI::Range(2, 120));
  app.add_option("--per-class", synth.corpus.per_class, "Sequences per class (default 40; with --quick 6)")
      ->default_str("")
      ->check(CLI::Range(2, 1000));
  app.add_option("--seed", synth.corpus.seed, "Random seed")->check(WholeAtLeast(0));
  app.add_flag("--force", force, "Replace a previous demo in --out");
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    const OutputGuard guard({{out, "--out", /*folder=*/true}}, {});
    const int steps = quick ? 7 : 11;
    if (!quick) {
      synth.corpus.max_frames = 128;  // the generator's 32 steps x stride 4
      // A classifier and a generator need more than the data path's few sequences.
      if (app.count("--classes") == 0) synth.corpus.classes = 6;
      if (app.count("--per-class") == 0) synth.corpus.per_class = 40;
    }
    const auto start = Clock::now();
    const fs::path dir(out);
    if (fs::exists(dir) && !fs::is_empty(dir) && !force && !fs::exists(dir / "report.json"))
      throw core::UsageError(out + " is not empty and holds no earlier demo; use --force");
    nlohmann::ordered_json report = {{"dsag", core::Version()}, {"threads", runtime.threads()}};

    auto t = Clock::now();
    spdlog::info("[1/{}] synth: {} classes x {} sequences, {} layout", steps, synth.corpus.classes,
                 synth.corpus.per_class, format);
    const auto s = synth::WriteSynthCorpus(synth, synth::ParseSynthFormat(format),
                                          (dir / "corpus").string(), /*force=*/true,
                                          core::MakeProvenance("synth", CommandLine(argc, argv)));
    report["synth"] = {{"sequences", s.sequences},   {"frames", s.frames},
                       {"detections", s.detections}, {"files", s.files},
                       {"bytes", s.bytes},           {"seconds", Since(t)}};

    const std::string truth = (dir / "corpus" / "truth.h5").string();
    spdlog::info("[2/{}] validate {}", steps, truth);
    const auto v = formats::ValidateDataset(truth);
    report["validate"] = {{"ok", v.ok}, {"problems", v.problems}};
    if (!v.ok) throw core::InputError(truth, "", v.Summary());

    spdlog::info("[3/{}] inspect", steps);
    const formats::DatasetReader reader(truth);
    const std::string inspect_text = formats::FormatSummary(formats::Summarize(reader));

    t = Clock::now();
    spdlog::info("[4/{}] prep: track, filter, refine the {} files", steps, format);
    prep::PrepOptions prep_options;
    formats::ConfigBinder binder;
    prep_options.Bind(&binder);
    binder.LoadString(prep::DefaultPrepConfig(), "built-in configs/ntu_xpose.yaml");
    prep_options.Finalize("built-in configs/ntu_xpose.yaml");
    prep_options.source = format;
    prep::PrepInput prep_input;
    prep_input.root = (dir / "corpus").string();
    prep::UseManifest("", &prep_input, &prep_options);  // the corpus's class table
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
    spdlog::info("[5/{}] compare dataset.h5 with the truth", steps);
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
    spdlog::info("[6/{}] metrics: MMD of one half of each class against the other", steps);
    report["mmd_half_vs_half"] = HalfVsHalfMmd(reader.ReadAll(), 64);
    report["mmd_half_vs_half"]["seconds"] = Since(t);

    std::vector<std::string> pictures;
    std::string metrics_md, generated_path;
    if (!quick) {
      const formats::SplitSelector train_part{"cross_subject", formats::SplitPart::kTrain};
      const formats::SplitSelector test_part{"cross_subject", formats::SplitPart::kTest};
      t = Clock::now();
      spdlog::info("[7/{}] classifier: ctrgcn-lite on the training split, {} epochs", steps, classifier_epochs);
      const std::string clf = (dir / "classifier.pt").string();
      {
        classifier::TrainOptions o;
        formats::ConfigBinder b;
        o.Bind(&b);
        o.epochs = classifier_epochs;
        const formats::MotionSet train_set(dataset, train_part);
        const auto summary = classifier::TrainClassifier(train_set, o, clf, false, b.Dump());
        const formats::MotionSet test_set(dataset, test_part);
        auto loaded = classifier::LoadClassifier(clf);
        const auto map = classifier::MatchClasses(loaded.info, test_set, clf, true);
        const auto inf = classifier::RunInference(*loaded.model, loaded.info.transform, test_set, map);
        std::vector<int> truth(test_set.size());
        for (int64_t i = 0; i < test_set.size(); ++i) truth[i] = map[test_set.label(i)];
        const auto ev = classifier::Evaluate(inf, truth);
        report["classifier"] = nlohmann::ordered_json{{"out", clf},
                                                      {"epochs", classifier_epochs},
                                                      {"train_samples", summary.train_samples},
                                                      {"test_samples", ev.n},
                                                      {"test_top1", JsonNumber(ev.top1)},
                                                      {"seconds", Since(t)}};
      }

      t = Clock::now();
      spdlog::info("[8/{}] generator: DSAG (configs/dsag_tiny.yaml) on the training split, {} epochs", steps,
                   generator_epochs);
      const fs::path run = dir / "generator";
      fs::create_directories(run);
      {
        const formats::DatasetReader ds(dataset);
        model::TrainRequest r;
        model::SetTrainingData(ds, train_part, &r);
        formats::ConfigBinder b;
        r.config.Bind(&b);
        std::string source;
        b.LoadString(model::GeneratorConfigText("tiny", &source), source);
        b.Set("epochs=" + std::to_string(generator_epochs), "dsag demo");
        b.Set("restarts=" + std::to_string(generator_restarts), "dsag demo");
        r.out_dir = run.string();
        if (fs::exists(run / "last.pt")) fs::remove(run / "last.pt");
        const model::TrainResult tr = model::TrainGenerator(r);
        WriteLossChart((run / "loss.png").string(), tr.log);
        int candidates = 1;
        if (const fs::path chosen = run / "restarts" / "chosen.json"; fs::exists(chosen)) {
          const std::vector<uint8_t> bytes = formats::ReadFileBytes(chosen.string());
          candidates = static_cast<int>(nlohmann::json::parse(bytes.begin(), bytes.end()).at("candidates").size());
        }
        const double motion =
            tr.log.empty() ? std::nan("") : tr.log.back().Term("3d") / tr.log.back().static_3d;
        report["generator"] = nlohmann::ordered_json{{"out", (run / "last.pt").string()},
                               {"epochs", generator_epochs},
                               {"restarts", generator_restarts},
                               {"restart_candidates", candidates},
                               {"final_3d_over_static", std::isfinite(motion) ? nlohmann::ordered_json(motion)
                                                                              : nlohmann::ordered_json()},
                               {"seed", model::LoadGenerator((run / "last.pt").string()).info.config.seed},
                               {"train_samples", tr.samples},
                               {"parameters", tr.parameters},
                               {"first_loss", tr.log.empty() ? 0.0 : tr.log.front().loss},
                               {"final_loss", tr.log.empty() ? 0.0 : tr.log.back().loss},
                               {"samples_per_second", tr.log.empty() ? 0.0 : tr.log.back().samples_per_second},
                               {"seconds", Since(t)}};
      }

      t = Clock::now();
      spdlog::info("[9/{}] generate the test split's class counts", steps);
      const std::string generated = (dir / "generated.h5").string();
      {
        const model::LoadedGenerator g = model::LoadGenerator((run / "last.pt").string());
        const formats::DatasetReader ds(dataset);
        model::GenerateRequest req;
        for (int64_t i : formats::SelectSplit(ds.metadata(), test_part.name, test_part.part, dataset))
          req.labels.push_back(ds.metadata()[i].label);
        std::sort(req.labels.begin(), req.labels.end());
        req.seed = static_cast<uint64_t>(synth.corpus.seed);
        core::Dataset gen;
        gen.skeleton = g.info.skeleton;
        gen.class_names = g.info.class_names;
        gen.class_source_ids = g.info.class_source_ids;
        gen.sequences = model::Generate(g, req);
        gen.provenance = core::MakeProvenance("generated", CommandLine(argc, argv),
                                              "checkpoint: " + (run / "last.pt").string() + "\n");
        formats::WriteDataset(generated, gen);
        report["generate"] = nlohmann::ordered_json{{"out", generated}, {"sequences", gen.sequences.size()}, {"seconds", Since(t)}};
      }

      t = Clock::now();
      spdlog::info("[10/{}] metrics score: generated vs the test split", steps);
      {
        ScoreCommand sc;
        sc.real.path = dataset;
        sc.real.split = test_part;
        sc.real_split = test_part.ToString();
        sc.generated.path = generated;
        sc.classifier = clf;
        sc.out = (dir / "score").string();
        sc.options.repeats = 5;
        sc.cache = (dir / "cache").string();
        sc.quiet = true;
        sc.command_line = CommandLine(argc, argv);
        RunScore(sc);
        metrics_md = (dir / "score" / "metrics.md").string();
        std::ifstream in((dir / "score" / "metrics.json").string());
        nlohmann::json m;
        in >> m;
        report["score"] = nlohmann::ordered_json{{"out", sc.out}, {"metrics", m.value("summary", nlohmann::json::object())},
                           {"seconds", Since(t)}};
      }
      generated_path = generated;
    }

    t = Clock::now();
    spdlog::info("[{}/{}] render{}", steps, steps, quick ? "" : ": real beside generated per class");
    if (!generated_path.empty()) pictures = RealBesideGenerated(dataset, generated_path, dir / "render");
    std::vector<std::string> files =
        RenderExamples(reader, formats::DatasetReader(dataset), dir / "render", 4);
    files.insert(files.end(), pictures.begin(), pictures.end());
    report["render"] = {{"files", files}, {"seconds", Since(t)}};

    report["seconds"] = Since(start);
    const std::string text = report.dump(2) + "\n";
    formats::WriteFileAtomic((dir / "report.json").string(),
                             reinterpret_cast<const uint8_t*>(text.data()), text.size());
    // stdout is one result: the report as JSON with --json, else a text summary.
    if (json) {
      std::cout << text;
    } else {
      std::cout << inspect_text << "\n";
      if (!metrics_md.empty()) {
        std::ifstream md(metrics_md);
        std::cout << std::string(std::istreambuf_iterator<char>(md), {}) << "\n";
        std::cout << "metrics: " << metrics_md << "\n";
      }
      for (const auto& p : files) std::cout << "picture: " << p << "\n";
      std::cout << "report: " << (dir / "report.json").string() << "\n";
    }
    spdlog::info("demo finished in {:.1f} s; report: {}", Since(start),
                 (dir / "report.json").string());
    return kExitOk;
  });
}

}  // namespace dsag::cli
