// dsag prep: estimator outputs -> tracked, filtered, refined, labelled
// dataset (prep/pipeline.h does the work); dsag merge: shard outputs -> one
// dataset.
#include <spdlog/spdlog.h>

#include <cstdio>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/output_guard.h"
#include "core/error.h"
#include "core/logging.h"
#include "core/version.h"
#include "formats/config.h"
#include "formats/input_limits.h"
#include "prep/default_config.h"
#include "prep/pipeline.h"

namespace dsag::cli {

int RunPrep(int argc, char** argv) {
  CLI::App app("Turn ExPose / VIBE outputs into a tracked, filtered, refined, labelled dataset",
               "dsag prep");
  CommonOptions common;
  std::string in, out, config, source, manifest, body_model, shard;
  std::vector<std::string> sets;
  bool no_refine = false, resume = false, json = false;
  AddCommonOptions(&app, &common);
  AddJsonFlag(&app, &json);
  app.add_option("--in", in, "Folder with one subfolder per video")->required();
  app.add_option("--out", out, "Output dataset (.h5), written atomically")->required();
  app.add_option("--source", source, "expose | vibe (default: the config's)")
      ->check(CLI::IsMember({"expose", "vibe"}));
  app.add_option("--config", config,
                 "YAML config; the built-in default is configs/ntu_xpose.yaml (NTU-Xpose)");
  app.add_option("--set", sets, "Override one config key: --set filters.min_frames=40")->take_all();
  app.add_option("--manifest", manifest,
                 "CSV mapping folder -> name, class and ids; with label, class_name and source_id "
                 "it is the class table ('': <in>/manifest.csv when it is one; none: NTU names)");
  app.add_option("--body-model", body_model,
                 "SMPL-X/SMPL-H/SMPL .npz for the rest skeleton (sets rest_offsets: body_model)");
  app.add_flag("--no-refine", no_refine, "Skip the refinement (refine.enabled: false)");
  app.add_flag("--resume", resume,
               "Continue an interrupted run from <out>.journal without redoing finished videos");
  app.add_option("--shard", shard, "K/N: process every N-th video from the K-th (1-based)");
  int64_t max_input_bytes = 0;
  app.add_option("--max-input-bytes", max_input_bytes,
                 "Accept estimator files inflating up to this many bytes (0: up to 64 MiB, or "
                 "100 x the compressed size, at most 16 GiB)")
      ->check(WholeAtLeast(0));
  int64_t stop_after = -1;
  app.add_option("--stop-after", stop_after,
                 "Stop after N more videos without writing --out (continue with --resume; default: none, run to the end)")
      ->check(WholeAtLeast(0))
      ->default_str("");
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    const OutputGuard guard({{out, "--out"}}, {{in, "--in"},
                                              {manifest == "none" ? "" : manifest, "--manifest"},
                                              {config, "--config"},
                                              {body_model, "--body-model"}});
    if (max_input_bytes > 0)
      formats::SetInputLimits(formats::InputLimitsOfMaxBytes(static_cast<uint64_t>(max_input_bytes)));
    // The built-in config, then the file, then --set, then the flags.
    prep::PrepOptions options;
    formats::ConfigBinder binder;
    options.Bind(&binder);
    binder.LoadString(prep::DefaultPrepConfig(), "built-in configs/ntu_xpose.yaml");
    if (!config.empty()) binder.LoadFile(config);
    for (const std::string& s : sets) binder.Set(s, "--set");
    if (app.count("--source")) options.source = source;
    if (no_refine) options.refine = false;
    if (!body_model.empty()) {
      options.body_model = body_model;
      options.rest_offsets = "body_model";
    }
    options.Finalize(config.empty() ? "built-in configs/ntu_xpose.yaml" : config);
    prep::PrepInput input;
    input.root = in;
    prep::UseManifest(manifest, &input, &options);  // one class table per corpus
    input.stop_after = stop_after;
    if (!shard.empty()) {
      const auto k_n = prep::ParseShard(shard);
      if (!k_n)
        throw core::UsageError("prep: --shard must be K/N with 1 <= K <= N, got '" + shard + "'");
      input.shard_index = k_n->first;
      input.shard_count = k_n->second;
    }
    const std::string problem = options.Check();
    if (!problem.empty()) throw core::UsageError("prep options: " + problem);

    core::ProgressBarOptions bar_options;
    bar_options.label = "prep";
    bar_options.extra_name = "rejects";
    core::ProgressBar bar(bar_options);
    const prep::PrepReport report = prep::RunPrep(
        input, options, out, resume,
        core::MakeProvenance(options.source, CommandLine(argc, argv, {"--resume", "--stop-after="}),
                             binder.Dump()),
        &bar);
    bar.Finish();
    nlohmann::ordered_json reasons = nlohmann::ordered_json::object();
    for (const auto& [reason, count] : report.rejects_by_reason) reasons[reason] = count;
    PrintSummary(nlohmann::ordered_json{
        {"in", in},
        {"out", out},
        {"source", options.source},
        {"shard", std::to_string(input.shard_index) + "/" + std::to_string(input.shard_count)},
        {"videos", report.videos},
        {"all_videos", report.all_videos},
        {"resumed", report.resumed},
        {"sequences", report.sequences},
        {"frames", report.frames},
        {"detections", report.detections},
        {"rejects", report.rejects},
        {"rejects_by_reason", reasons},
        {"internal_errors", report.internal_errors},
        {"stopped", report.stopped},
        {"refine", options.refine},
        {"seconds", report.time_s},
        {"frames_per_second", report.time_s > 0 ? report.frames / report.time_s : 0.0},
        {"threads", runtime.threads()}}, json, "dsag prep: " + in + " -> " + out);
    if (report.internal_errors > 0) return kExitInternal;
    if (report.stopped) {
      std::fprintf(stderr, "dsag prep: stopped as asked; run again with --resume to go on\n");
      return kExitOk;
    }
    if (report.videos == 0 && report.all_videos > 0) {
      // A job array with more tasks than videos: an empty shard is no error.
      std::fprintf(stderr, "dsag prep: shard %s has no video (%lld in all); %s is empty\n",
                   shard.c_str(), static_cast<long long>(report.all_videos), out.c_str());
      return kExitOk;
    }
    if (report.sequences == 0) {
      std::fprintf(stderr, "dsag prep: no sequence survived (%lld videos); %s lists every reject\n",
                   static_cast<long long>(report.videos), out.c_str());
      return kExitBadInput;
    }
    return kExitOk;
  });
}

int RunMerge(int argc, char** argv) {
  CLI::App app("Join dataset files (prep --shard outputs) into one, in name order",
               "dsag merge");
  CommonOptions common;
  std::string out;
  std::vector<std::string> inputs;
  prep::MergeOptions options;
  bool json = false;
  AddCommonOptions(&app, &common);
  AddJsonFlag(&app, &json);
  app.add_option("OUT", out, "Output dataset (.h5), written atomically")->required();
  app.add_flag("--allow-partial", options.allow_partial_shards,
               "Merge prep shards even when some of the N are missing");
  app.add_option("IN", inputs, "Input datasets")->required()->check(CLI::ExistingFile);
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    std::vector<GuardedInput> guarded;
    for (const std::string& i : inputs) guarded.push_back({i, "IN"});
    const OutputGuard guard({{out, "OUT"}}, guarded);
    core::Provenance provenance = core::MakeProvenance("", CommandLine(argc, argv), "");
    const prep::MergeReport report = prep::MergeDatasets(inputs, out, provenance, options);
    PrintSummary(nlohmann::ordered_json{{"out", out},
                                        {"inputs", report.inputs},
                                        {"sequences", report.sequences},
                                        {"frames", report.frames},
                                        {"rejects", report.rejects}},
                 json, "dsag merge: " + std::to_string(inputs.size()) + " files -> " + out);
    return kExitOk;
  });
}

}  // namespace dsag::cli
