// dsag metrics mmd|fid|diversity: scores on plain arrays (docs/METRICS.md).
// Parsing and printing only; metrics/files.h does the work.
#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "metrics/files.h"
#include "metrics/report.h"

namespace dsag::cli {

int RunMetrics(int argc, char** argv) {
  CLI::App app("Score a generated set on plain arrays: MMD-A/MMD-S, FID, diversity",
               "dsag metrics");
  app.require_subcommand(1);
  CommonOptions common;
  bool json = false;

  metrics::MmdFiles mmd_files;
  metrics::MmdOptions mmd;
  std::string variant = "dsag";
  CLI::App* mmd_app = app.add_subcommand("mmd", "MMD-A and MMD-S of joints arrays");
  mmd_app->add_option("--real", mmd_files.real, "Real joints .npy")
      ->required()
      ->check(CLI::ExistingFile);
  mmd_app->add_option("--generated", mmd_files.generated, "Generated joints .npy")
      ->required()
      ->check(CLI::ExistingFile);
  mmd_app->add_option("--variant", variant, "dsag (release) or sagcn (SA-GCN / Kinetic-GAN)")
      ->check(CLI::IsMember({"dsag", "sagcn"}));
  mmd_app->add_option("--labels-real", mmd_files.real_labels, "Labels (N,) of the real set")
      ->check(CLI::ExistingFile);
  mmd_app
      ->add_option("--labels-generated", mmd_files.generated_labels,
                   "Labels (N,) of the generated set")
      ->check(CLI::ExistingFile);
  mmd_app->add_option("--num-classes", mmd_files.num_classes, "Labels must be below this (0: any)");
  mmd_app->add_option("--max-per-class", mmd.max_per_class, "sagcn: first sequences per class");
  mmd_app->add_option("--block-size", mmd.block_size, "Rows per GEMM block");

  metrics::FidFiles fid_files;
  metrics::FrechetOptions fid;
  CLI::App* fid_app = app.add_subcommand("fid", "Frechet distance of features or saved stats");
  fid_app->add_option("--real", fid_files.real, "Ground truth: features (N,D) .npy or stats .npz")
      ->required()
      ->check(CLI::ExistingFile);
  fid_app->add_option("--generated", fid_files.generated, "Features .npy or stats .npz")
      ->required()
      ->check(CLI::ExistingFile);
  fid_app->add_option("--save-stats", fid_files.save_stats,
                      "Write the real set's mu/sigma .npz (never overwrites)");
  fid_app->add_option("--eps", fid.eps, "Diagonal offset of the retry");

  std::string features, labels;
  metrics::DiversityOptions diversity;
  CLI::App* div_app = app.add_subcommand("diversity", "Diversity and multimodality of features");
  div_app->add_option("--features", features, "Features (N,D) .npy")
      ->required()
      ->check(CLI::ExistingFile);
  div_app->add_option("--labels", labels, "Labels (N,) .npy")->required()->check(CLI::ExistingFile);
  div_app->add_option("--seed", diversity.seed, "NumPy RandomState seed");
  div_app->add_option("--diversity-pairs", diversity.diversity_pairs, "Random pairs");
  div_app->add_option("--multimodality-pairs", diversity.multimodality_pairs, "Pairs per class");
  div_app->add_option("--num-classes", diversity.num_classes, "Classes 0..C-1 (0: max label + 1)");

  for (CLI::App* sub : {mmd_app, fid_app, div_app}) {
    AddCommonOptions(sub, &common);
    sub->add_flag("--json", json, "Print one JSON object");
  }

  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    if (mmd_app->parsed()) {
      mmd.variant = metrics::ParseMmdVariant(variant);
      const metrics::MmdResult result = metrics::MmdFromFiles(mmd_files, mmd);
      if (json)
        PrintJson(metrics::MmdJson(result, mmd));
      else
        std::cout << metrics::MmdText(result, mmd);
    } else if (fid_app->parsed()) {
      const metrics::FidRun run = metrics::FidFromFiles(fid_files, fid);
      if (json)
        PrintJson(metrics::FrechetJson(run.result, run.real, run.generated));
      else
        std::cout << metrics::FrechetText(run.result, run.real, run.generated);
    } else {
      const metrics::DiversityResult result =
          metrics::DiversityFromFiles(features, labels, diversity);
      if (json)
        PrintJson(metrics::DiversityJson(result, diversity));
      else
        std::cout << metrics::DiversityText(result, diversity);
    }
    return kExitOk;
  });
}

}  // namespace dsag::cli
