// dsag synth: the procedural NTU-style corpus in ExPose or VIBE file layouts
// plus its clean truth (synth/corpus.h does the work).
#include <chrono>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/output_guard.h"
#include "core/version.h"
#include "synth/corpus.h"

namespace dsag::cli {

int RunSynth(int argc, char** argv) {
  CLI::App app("Write a synthetic NTU-style corpus in ExPose or VIBE layouts with its truth",
               "dsag synth");
  CommonOptions common;
  std::string out, format, config, joblib_variant;
  // The help shows the real defaults; a flag overrides the config only when given.
  const synth::SynthCorpusOptions defaults;
  int classes = defaults.classes, per_class = defaults.per_class, seed = defaults.seed;
  bool force = false;
  AddCommonOptions(&app, &common);
  app.add_option("--out", out, "Output folder (must be empty unless --force)")->required();
  app.add_option("--format", format, "expose | vibe")
      ->required()
      ->check(CLI::IsMember({"expose", "vibe"}));
  app.add_option("--config", config, "YAML config (configs/synth.yaml lists every knob)");
  app.add_option("--classes", classes, "Action classes, 1..120")
      ->check(CLI::Range(1, 120));
  app.add_option("--per-class", per_class, "Sequences per class")
      ->check(WholeAtLeast(1));
  app.add_option("--seed", seed, "Random seed")->check(WholeAtLeast(0));
  app.add_option(
         "--joblib-variant", joblib_variant,
         "vibe: old = protocol 3 unaligned (joblib 0.14, default), new = protocol 4 aligned")
      ->check(CLI::IsMember({"old", "new"}));
  app.add_flag("--force", force, "Write into a non-empty folder, replacing a previous corpus");
  bool json = false;
  AddJsonFlag(&app, &json);
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    const OutputGuard guard({{out, "--out", /*folder=*/true}}, {{config, "--config"}});
    // Defaults, then the config file, then flags given on the command line.
    synth::SynthOptions options;
    formats::ConfigBinder binder;
    synth::BindSynthOptions(&options, &binder);
    if (!config.empty()) binder.LoadFile(config);
    if (app.count("--classes")) options.corpus.classes = classes;
    if (app.count("--per-class")) options.corpus.per_class = per_class;
    if (app.count("--seed")) options.corpus.seed = seed;
    if (app.count("--joblib-variant")) options.joblib_variant = joblib_variant;
    const auto start = std::chrono::steady_clock::now();
    const synth::SynthSummary s = synth::WriteSynthCorpus(
        options, synth::ParseSynthFormat(format), out, force,
        core::MakeProvenance("synth", CommandLine(argc, argv), binder.Dump()));
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    PrintSummary(nlohmann::ordered_json{{"out", out},
                                     {"format", format},
                                     {"classes", options.corpus.classes},
                                     {"sequences", s.sequences},
                                     {"frames", s.frames},
                                     {"detections", s.detections},
                                     {"files", s.files},
                                     {"bytes", s.bytes},
                                     {"seconds", seconds},
                                     {"threads", runtime.threads()}},
                 json, "dsag synth: " + out);
    return kExitOk;
  });
}

}  // namespace dsag::cli
