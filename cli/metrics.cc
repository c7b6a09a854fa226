// dsag metrics mmd|fid|diversity: scores on plain arrays (docs/METRICS.md).
// Parsing and printing only; metrics/files.h does the work.
#include <iostream>
#include <optional>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/output_guard.h"
#include "cli/metrics_score.h"
#include "core/error.h"
#include "metrics/files.h"
#include "metrics/report.h"

namespace dsag::cli {

int RunMetrics(int argc, char** argv) {
  CLI::App app(
      "Scores of a generated set: score (the paper's Table 2 row, reports, CI gate) and table; "
      "mmd, fid and diversity on plain arrays",
      "dsag metrics");
  app.require_subcommand(1);
  CommonOptions common;
  // Global options may come before the subcommand too: dsag metrics --threads 1 mmd ...
  AddCommonOptions(&app, &common);
  bool json = false;

  metrics::MmdFiles mmd_files;
  metrics::MmdOptions mmd;
  std::string variant = "dsag";
  CLI::App* mmd_app = app.add_subcommand(
      "mmd", "MMD-A and MMD-S of two motion sets (.npy, .npz or dataset .h5)");
  mmd_app->option_defaults()->always_capture_default();
  mmd_app
      ->add_option("--real", mmd_files.real,
                   "Real set: joints .npy (N,T,J*3|J,3|P,J,3), .npz or dataset .h5 (with --split)")
      ->required()
      ->check(CLI::ExistingFile);
  mmd_app->add_option("--generated", mmd_files.generated, "Generated set: the same forms")
      ->required()
      ->check(CLI::ExistingFile);
  mmd_app->add_option("--split", mmd_files.real_split,
                      "Split of a real dataset, e.g. xsub:test ('': every sequence)");
  mmd_app->add_option("--split-generated", mmd_files.generated_split,
                      "Split of a generated .h5 ('': every sequence)");
  mmd_app->add_option("--variant", variant, "dsag (release) or sagcn (SA-GCN / Kinetic-GAN)")
      ->check(CLI::IsMember({"dsag", "sagcn"}));
  mmd_app->add_option("--labels-real", mmd_files.real_labels, "Labels (N,) .npy of a real .npy")
      ->check(CLI::ExistingFile);
  mmd_app
      ->add_option("--labels-generated", mmd_files.generated_labels,
                   "Labels (N,) .npy of a generated .npy")
      ->check(CLI::ExistingFile);
  mmd_app->add_option("--lengths-real", mmd_files.real_lengths,
                      "Frame counts (N,) .npy of a ragged real .npy")
      ->check(CLI::ExistingFile);
  mmd_app->add_option("--lengths,--lengths-generated", mmd_files.generated_lengths,
                      "Frame counts (N,) .npy of a ragged generated .npy")
      ->check(CLI::ExistingFile);
  mmd_app->add_option("--key", mmd_files.key, "The joints member of an .npz ('': joints, or its only member)");
  mmd_app->add_option("--key-generated", mmd_files.key_generated, "The same for the generated .npz ('': --key)");
  mmd_app->add_option("--actor", mmd_files.actor,
                      "Actor slots compared: all (one-actor sequences duplicated), 1 or 2")
      ->check(CLI::IsMember({"all", "1", "2"}));
  mmd_app->add_option("--length", mmd_files.length,
                      "Ragged inputs to T frames: pad (repeat the last frame) or resample "
                      "('': pad where needed)")
      ->check(CLI::IsMember({"", "pad", "resample"}));
  mmd_app->add_option("--frames", mmd_files.frames, "T (0: the generated set's longest)")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 20));
  mmd_app->add_flag("--by-class", mmd_files.by_class,
                    "Per-class breakdown by the labels a dataset or .npz carries");
  mmd_app->add_option("--num-classes", mmd_files.num_classes, "Labels must be below this (0: any)");
  mmd_app->add_option("--max-per-class", mmd.max_per_class, "sagcn: first sequences per class");
  mmd_app->add_option("--block-size", mmd.block_size, "Rows per GEMM block");

  metrics::FidFiles fid_files;
  metrics::FrechetOptions fid;
  CLI::App* fid_app = app.add_subcommand(
      "fid", "Frechet distance of features or saved stats: fid [--real] A [--generated] B");
  std::vector<std::string> fid_positional;
  fid_app->option_defaults()->always_capture_default();
  fid_app->add_option("--real", fid_files.real, "Ground truth: features (N,D) .npy / .npz, or stats .npz")
      ->check(CLI::ExistingFile);
  fid_app->add_option("--generated", fid_files.generated, "Features .npy or stats .npz")
      ->check(CLI::ExistingFile);
  fid_app->add_option("INPUTS", fid_positional, "The same as --real then --generated (pytorch-fid's order)")
      ->check(CLI::ExistingFile)
      ->expected(0, 2);
  fid_app->add_option("--save-stats", fid_files.save_stats,
                      "Write the real set's mu/sigma .npz (never overwrites); with one input, "
                      "only that");
  fid_app->add_option("--eps", fid.eps, "Diagonal offset of the retry");
  fid_app->add_option("--key", fid_files.key, "The features member of an .npz ('': features, or its only member)");
  fid_app->add_option("--key-generated", fid_files.key_generated, "The same for the generated .npz ('': --key)");

  std::string features, labels, features_key;
  metrics::DiversityOptions diversity;
  CLI::App* div_app = app.add_subcommand("diversity", "Diversity and multimodality of features");
  div_app->option_defaults()->always_capture_default();
  div_app->add_option("--features", features, "Features (N,D) .npy, or an .npz with features and labels")
      ->required()
      ->check(CLI::ExistingFile);
  div_app->add_option("--labels", labels, "Labels (N,) .npy ('': the .npz's labels)")
      ->check(CLI::ExistingFile);
  div_app->add_option("--key", features_key, "The features member of an .npz ('': features, or its only member)");
  div_app->add_option("--seed", diversity.seed, "NumPy RandomState seed");
  div_app->add_option("--diversity-pairs", diversity.diversity_pairs, "Random pairs");
  div_app->add_option("--multimodality-pairs", diversity.multimodality_pairs, "Pairs per class");
  div_app->add_option("--num-classes", diversity.num_classes, "Classes 0..C-1 (0: max label + 1)");

  ScoreCommand score;
  std::string tolerance = "5%";
  CLI::App* score_app = app.add_subcommand(
      "score", "A generated set against a real split: MMD-A/S, FID, DS, MS, accuracy with intervals");
  score_app->option_defaults()->always_capture_default();
  score_app->add_option("--real", score.real.path, "Real set: dataset .h5 (with --split), .npy or .npz")
      ->required()
      ->check(CLI::ExistingFile);
  score_app->add_option("--split", score.real_split, "Split of a real dataset, e.g. xsub:test");
  score_app->add_option("--labels-real", score.real.labels, "Labels (N,) .npy of a real joints .npy")
      ->check(CLI::ExistingFile);
  score_app->add_option("--lengths-real", score.real.lengths, "Frame counts (N,) .npy of a real .npy")
      ->check(CLI::ExistingFile);
  score_app->add_option("--generated", score.generated.path,
                        "Generated set: .h5, joints .npy (N,T,J*3|J,3|P,J,3) or .npz")
      ->required()
      ->check(CLI::ExistingFile);
  score_app->add_option("--labels-generated", score.generated.labels, "Labels (N,) .npy of a joints .npy")
      ->check(CLI::ExistingFile);
  score_app->add_option("--lengths", score.generated.lengths, "Frame counts (N,) .npy of a joints .npy")
      ->check(CLI::ExistingFile);
  score_app->add_option("--classifier,--model", score.classifier,
                        "Trained classifier .pt (sidecar .json beside it); --model as in `classifier eval`")
      ->check(CLI::ExistingFile);
  AddCanonicalOptions(score_app, &score.canonical);
  score_app->add_option("--extractor", score.extractor,
                        "Instead of --classifier: a TorchScript module returning (logits, features), "
                        "its .json beside it (docs/CLASSIFIER.md)")
      ->check(CLI::ExistingFile);
  score_app->add_option("--out", score.out, "Folder for metrics.json, .md, .csv, per_class.csv, per_class_fid.png")
      ->required();
  score_app->add_option("--preset", score.preset, "Per-class counts: ntu|uestc (300), humanact12|h36m (test counts)")
      ->check(CLI::IsMember({"ntu", "uestc", "humanact12", "h36m"}));
  score_app->add_option("--per-class", score.per_class, "Generated samples drawn per class (overrides --preset)");
  CLI::Option* repeats = score_app->add_option(
      "--repeats", score.options.repeats,
      "Replications R (default 20; a generated set of R replications: its R)");
  score_app->add_option("--seed", score.options.seed, "Seed of the draws (docs/METRICS.md)");
  score_app->add_option("--mmd-variant", score.mmd_variant, "dsag (release) or sagcn")
      ->check(CLI::IsMember({"dsag", "sagcn"}));
  score_app->add_option("--length", score.length, "pad (repeat the last frame, the default) or resample, to T")
      ->check(CLI::IsMember({"pad", "resample"}));
  score_app->add_option("--frames", score.options.frames, "The protocol's T (0: the generated set's longest)");
  score_app->add_option("--interval", score.interval, "standard_error (1.96 sigma/sqrt R) or actor_variance")
      ->check(CLI::IsMember({"standard_error", "actor_variance"}));
  score_app->add_option("--baseline", score.baseline, "A previous metrics.json: exit 3 on a regression")
      ->check(CLI::ExistingFile);
  score_app->add_option("--tolerance", tolerance, "Allowed worsening, relative to the baseline (5% or 0.05)");
  score_app->add_option("--tolerance-abs", score.tolerance_abs, "Allowed worsening, absolute, instead of --tolerance (default: none)")->default_str("");
  score_app->add_option("--cache", score.cache, "Real-feature cache folder ('': $XDG_CACHE_HOME/dsag)");
  score_app->add_flag("--no-cache", score.no_cache, "Neither read nor write the feature cache");
  score_app->add_option("--block-size", score.options.mmd_block, "Rows per MMD GEMM block");
  score_app->add_option("--save-real", score.save_real,
                        "Write the real side (joints, features, checksums) as .npz for later "
                        "scores without the dataset (never overwrites)");
  score_app->add_option("--dump", score.dump,
                        "Folder for the prepared joints, features and every draw as .npy (audits)");

  TableCommand table;
  bool latex = false, csv = false, markdown = false;
  CLI::App* table_app =
      app.add_subcommand("table", "The paper's table from many metrics.json (rows = runs)");
  table_app->add_option("runs", table.runs, "metrics.json files or run folders")->required();
  table_app->add_flag("--markdown", markdown, "Markdown (the default)");
  table_app->add_flag("--latex", latex, "LaTeX tabular (booktabs)");
  table_app->add_flag("--csv", csv, "CSV, every mean and half-width");
  AddCommonOptions(table_app, &common);

  for (CLI::App* sub : {mmd_app, fid_app, div_app, score_app}) {
    AddCommonOptions(sub, &common);
    sub->add_flag("--json", json, "Print one JSON object");
  }

  return RunCommand(app, argc, argv, [&]() -> int {
    Runtime runtime(common);
    if (score_app->parsed()) {
      score.tolerance = ParseTolerance(tolerance);
      score.repeats_given = repeats->count() > 0;
      score.json = json;
      score.quiet = common.quiet;
      score.command_line = CommandLine(argc, argv);
      return RunScore(score);
    }
    if (table_app->parsed()) {
      if (latex + csv + markdown > 1) throw core::UsageError("give one of --markdown, --latex, --csv");
      table.format = latex ? "latex" : csv ? "csv" : "markdown";
      return RunTable(table);
    }
    if (mmd_app->parsed()) {
      mmd.variant = metrics::ParseMmdVariant(variant);
      const metrics::MmdRun run = metrics::MmdFromFiles(mmd_files, mmd);
      if (json)
        PrintJson(metrics::MmdRunJson(run, mmd));
      else
        std::cout << metrics::MmdRunText(run, mmd);
    } else if (fid_app->parsed()) {
      for (const std::string& p : fid_positional) {
        if (fid_files.real.empty())
          fid_files.real = p;
        else if (fid_files.generated.empty())
          fid_files.generated = p;
        else
          throw core::UsageError("metrics fid: give two inputs (real, then generated), found more");
      }
      if (fid_files.real.empty())
        throw core::UsageError("metrics fid: give the real input (--real A or the first INPUT)");
      std::optional<OutputGuard> guard;
      if (fid_app->count("--save-stats"))
        guard.emplace(std::vector<GuardedOutput>{{fid_files.save_stats, "--save-stats"}},
                      std::vector<GuardedInput>{{fid_files.real, "--real"},
                                                {fid_files.generated, "--generated"}});
      const metrics::FidRun run = metrics::FidFromFiles(fid_files, fid);
      if (run.stats_only) {
        if (json)
          PrintJson(nlohmann::ordered_json{{"saved_stats", fid_files.save_stats},
                                           {"n", run.real.count},
                                           {"dim", run.real.mu.size()}});
        else
          std::cout << "wrote " << fid_files.save_stats << ": mu and sigma of " << run.real.count
                    << " features of D = " << run.real.mu.size() << "\n";
        return kExitOk;
      }
      if (json)
        PrintJson(metrics::FrechetJson(run.result, run.real, run.generated));
      else
        std::cout << metrics::FrechetText(run.result, run.real, run.generated);
    } else {
      const metrics::DiversityResult result =
          metrics::DiversityFromFiles(features, labels, diversity, features_key);
      if (json)
        PrintJson(metrics::DiversityJson(result, diversity));
      else
        std::cout << metrics::DiversityText(result, diversity);
    }
    return kExitOk;
  });
}

}  // namespace dsag::cli
