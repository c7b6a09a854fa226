// dsag import: whole-sequence datasets in their own files -> one dataset
// (prep/import.h does the work).
#include <cstdio>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/output_guard.h"
#include "core/error.h"
#include "core/logging.h"
#include "core/version.h"
#include "formats/config.h"
#include "prep/default_config.h"
#include "prep/import.h"
#include "prep/pipeline.h"
#include "refine/options.h"

namespace dsag::cli {
namespace {

// The effective options as YAML, for the output's provenance.
std::string OptionsYaml(const prep::ImportOptions& o) {
  std::ostringstream y;
  y << "import:\n"
    << "  source: " << o.source << "\n"
    << "  fps: " << o.fps << "\n"
    << "  source_fps: " << o.source_fps << "\n"
    << "  up: \"" << o.up << "\"\n"
    << "  topology: " << o.topology << "\n"
    << "  body_model: \"" << o.body_model << "\"\n"
    << "  manifest: \"" << o.manifest << "\"\n"
    << "  labels: \"" << o.labels << "\"\n"
    << "  babel_classes: " << o.babel_classes << "\n"
    << "  uestc_views: " << o.uestc_views << "\n"
    << "  min_frames: " << o.min_frames << "\n"
    << "  min_body_frames: " << o.bodies.min_body_frames << "\n"
    << "  refine: " << (o.refine ? "true" : "false") << "\n";
  return y.str();
}

std::string Indent(const std::string& yaml) {
  std::string out;
  size_t start = 0;
  while (start < yaml.size()) {
    const size_t end = yaml.find('\n', start);
    const std::string line = yaml.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (!line.empty()) out += "  " + line + "\n";
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return out;
}

}  // namespace

int RunImport(int argc, char** argv) {
  CLI::App app(
      "Read a whole-sequence dataset in the files its own tools ship (NTU RGB+D Kinect "
      ".skeleton files, AMASS .npz, ACTOR's HumanAct12 pickle and UESTC folder, VideoPose3D's "
      "Human3.6M npz) "
      "into one dataset file",
      "dsag import");
  CommonOptions common;
  prep::ImportOptions options;
  std::string out, config, refine_config;
  bool json = false;
  AddCommonOptions(&app, &common);
  AddJsonFlag(&app, &json);
  app.add_option("--source", options.source,
                 "ntu-kinect (a folder of .skeleton files, or one) | amass (a folder of .npz, "
                 "searched recursively, or one) | humanact12 (humanact12poses.pkl) | h36m "
                 "(VideoPose3D's data_3d_h36m.npz) | uestc (ACTOR's folder: "
                 "vibe_cache_refined.pkl and info/)")
      ->required()
      ->check(CLI::IsMember(prep::ImportSources()));
  app.add_option("--in", options.in, "The input file or folder")->required()->check(CLI::ExistingPath);
  app.add_option("--out", out, "Output dataset (.h5), written atomically")->required();
  app.add_option("--fps", options.fps,
                 "Resample to this frame rate (0, the default: keep the source's; AMASS is "
                 "often 120)")
      ->check(CLI::Range(0.0, 1000.0));
  app.add_option("--source-fps", options.source_fps,
                 "humanact12, uestc: the rate of the shipped frames (default: 20 for "
                 "HumanAct12, 30 for UESTC)")
      ->check(CLI::Range(0.0, 1000.0));
  app.add_option("--up", options.up,
                 "The input's up axis, turned to y: auto (detect: head above feet) | y | -y | z "
                 "| -z (default: amass z, humanact12, h36m and uestc auto, ntu-kinect y)")
      ->check(CLI::IsMember({"auto", "y", "-y", "z", "-z"}));
  app.add_option("--body-model", options.body_model,
                 "amass: SMPL+H / SMPL-X .npz for rest offsets from each file's betas (default: "
                 "the built-in template)")
      ->check(CLI::ExistingFile);
  app.add_option("--manifest", options.manifest,
                 "amass: CSV with folder (the .npz path under --in), name, class_name and/or "
                 "source_id, split_<name> (default: one class 'unlabelled')")
      ->check(CLI::ExistingFile);
  app.add_option("--labels", options.labels,
                 "amass: BABEL's babel_v1.0_release folder (train.json, val.json): one clip per "
                 "segment and action category, split 'babel' (default: --manifest, or none)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--babel-classes", options.babel_classes,
                 "amass --labels: babel60 | babel120 (BABEL's action-recognition subsets) | babel150")
      ->capture_default_str()
      ->check(CLI::IsMember({"babel60", "babel120", "babel150"}));
  app.add_option("--topology", options.topology,
                 "amass: smplh52 (SMPL-X files drop jaw and eyes) | smplx55 (SMPL-X files only)")
      ->capture_default_str()
      ->check(CLI::IsMember({"smplh52", "smplx55"}));
  app.add_option("--views", options.uestc_views,
                 "uestc: front (ACTOR's view normalisation: side 2 turned to face the camera, its "
                 "view 8 left out) | keep")
      ->capture_default_str()
      ->check(CLI::IsMember({"front", "keep"}));
  app.add_flag("--refine", options.refine,
               "Refine every sequence after import (temporal smoothness, single-axis fingers; "
               "sources with rotations: amass, humanact12, uestc)");
  app.add_option("--refine-config", refine_config,
                 "With --refine: YAML of refine keys (configs/refine.yaml; default: its values)")
      ->check(CLI::ExistingFile);
  app.add_option("--min-frames", options.min_frames,
                 "Reject sequences shorter than this (after resampling)")
      ->capture_default_str()
      ->check(WholeAtLeast(1));
  app.add_option("--min-body-frames", options.bodies.min_body_frames,
                 "ntu-kinect: bodies tracked in fewer frames are noise")
      ->capture_default_str()
      ->check(WholeAtLeast(0));
  app.add_option("--config", config,
                 "ntu-kinect: YAML whose `classes` is the class table (default: the built-in "
                 "NTU-120 table of configs/ntu_xpose.yaml)")
      ->check(CLI::ExistingFile);
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    const OutputGuard guard({{out, "--out"}}, {{options.in, "--in"},
                                              {options.body_model, "--body-model"},
                                              {options.manifest, "--manifest"},
                                              {options.labels, "--labels"},
                                              {config, "--config"},
                                              {refine_config, "--refine-config"}});
    formats::ConfigBinder refine_binder;
    options.refine_options.Bind(&refine_binder);
    if (!refine_config.empty()) {
      if (!options.refine) throw core::UsageError("import: --refine-config needs --refine");
      refine_binder.LoadFile(refine_config);
    }
    if (app.count("--views") && options.source != "uestc")
      throw core::UsageError("import: --views is for --source uestc");
    if (!config.empty() && options.source != "ntu-kinect")
      throw core::UsageError("import: --config (a class table) is for --source ntu-kinect");
    if (options.source == "ntu-kinect") {
      prep::PrepOptions prep_options;
      formats::ConfigBinder binder;
      prep_options.Bind(&binder);
      binder.LoadString(prep::DefaultPrepConfig(), "built-in configs/ntu_xpose.yaml");
      if (!config.empty()) binder.LoadFile(config);
      prep_options.Finalize(config.empty() ? "built-in configs/ntu_xpose.yaml" : config);
      options.ntu_classes = prep_options.classes;
    }
    const std::string problem = options.Check();
    if (!problem.empty()) throw core::UsageError("import options: " + problem);

    core::ProgressBarOptions bar_options;
    bar_options.label = "import";
    bar_options.extra_name = "rejects";
    core::ProgressBar bar(bar_options);
    const prep::ImportReport report = prep::RunImport(
        options, out,
        core::MakeProvenance(options.source, CommandLine(argc, argv, {}),
                             OptionsYaml(options) +
                                 (options.refine ? "refine:\n" + Indent(refine_binder.Dump()) : "")),
        &bar);
    bar.Finish();
    nlohmann::ordered_json reasons = nlohmann::ordered_json::object();
    for (const auto& [reason, count] : report.rejects_by_reason) reasons[reason] = count;
    PrintSummary(nlohmann::ordered_json{{"in", options.in},
                                        {"out", out},
                                        {"source", options.source},
                                        {"inputs", report.inputs},
                                        {"sequences", report.sequences},
                                        {"frames", report.frames},
                                        {"classes", report.classes},
                                        {"skeleton", report.skeleton},
                                        {"rest_offsets", report.rest},
                                        {"up", report.up},
                                        {"rejects", report.rejects},
                                        {"rejects_by_reason", reasons},
                                        {"internal_errors", report.internal_errors},
                                        {"seconds", report.time_s}},
                 json,
                 "dsag import: " + options.in + " -> " + out + " (" + options.source + ", " +
                     std::to_string(report.sequences) + " sequences, " +
                     std::to_string(report.rejects) + " rejects)");
    return report.internal_errors > 0 ? kExitInternal : kExitOk;
  });
}

}  // namespace dsag::cli
