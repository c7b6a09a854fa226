// dsag refine: re-refines every actor track of a dataset file (refine/ does
// the work; the summary of each track lands in its refine_* columns).
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/output_guard.h"
#include "core/logging.h"
#include "core/version.h"
#include "formats/config.h"
#include "formats/dataset.h"
#include "refine/refiner.h"

namespace dsag::cli {

int RunRefine(int argc, char** argv) {
  CLI::App app("Refine a dataset: temporal smoothness and single-axis fingers (or a baseline)",
               "dsag refine");
  CommonOptions common;
  std::string in, out, config, method;
  AddCommonOptions(&app, &common);
  app.add_option("--in", in, "Input dataset (.h5)")->required()->check(CLI::ExistingFile);
  app.add_option("--out", out, "Output dataset (.h5), written atomically")->required();
  app.add_option("--config", config, "YAML config (configs/refine.yaml lists every key)");
  app.add_option("--method", method, "ceres | savgol | one-euro | none (default: the config's)")
      ->check(CLI::IsMember({"ceres", "savgol", "one-euro", "none"}));
  bool json = false;
  AddJsonFlag(&app, &json);
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    // --out equal to --in is an atomic in-place rewrite.
    const OutputGuard guard({{out, "--out"}},
                            {{in, "--in", /*may_be_rewritten=*/true}, {config, "--config"}});
    // Defaults, then the config file, then flags given on the command line.
    refine::RefineOptions options;
    formats::ConfigBinder binder;
    options.Bind(&binder);
    if (!config.empty()) binder.LoadFile(config);
    if (app.count("--method")) options.method = method;
    if (app.count("--threads")) options.threads = runtime.threads();
    const std::string problem = options.Check();
    if (!problem.empty()) throw core::UsageError("refine options: " + problem);

    core::Dataset dataset = formats::ReadDataset(in);
    core::ProgressBarOptions bar_options;
    bar_options.label = "refine";
    bar_options.total = static_cast<int64_t>(dataset.sequences.size());
    bar_options.extra_name = "rejects";
    core::ProgressBar bar(bar_options);
    const refine::DatasetRefineReport report = refine::RefineDataset(&dataset, options, &bar);
    bar.Finish();
    dataset.provenance =
        core::MakeProvenance(dataset.provenance.source, CommandLine(argc, argv), binder.Dump());
    formats::WriteDataset(out, dataset);
    PrintSummary(nlohmann::ordered_json{
        {"in", in},
        {"out", out},
        {"method", options.method},
        {"sequences", report.sequences},
        {"frames", report.frames},
        {"ok", report.ok},
        {"not_converged", report.not_converged},
        {"failed", report.failed},
        {"too_short", report.too_short},
        {"rejected", report.rejected},
        {"seconds", report.time_s},
        {"frames_per_second", report.time_s > 0 ? report.frames / report.time_s : 0.0},
        {"threads", runtime.threads()}}, json, "dsag refine: " + in + " -> " + out);
    return kExitOk;
  });
}

}  // namespace dsag::cli
