// dsag train | generate | export-model: the DSAG generator (docs/MODEL.md).
#include <fmt/core.h>
#include <spdlog/spdlog.h>
#include <torch/cuda.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <map>
#include <numeric>
#include <optional>

#include "classifier/checkpoint.h"
#include "classifier/distributed.h"
#include "cli/commands.h"
#include "cli/generator.h"
#include "cli/common.h"
#include "cli/output_guard.h"
#include "core/error.h"
#include "core/launcher.h"
#include "core/version.h"
#include "formats/config.h"
#include "formats/dataset.h"
#include "formats/motion_set.h"
#include "formats/npy.h"
#include "formats/split.h"
#include "formats/torch_state_dict.h"
#include "model/builtin_configs.h"
#include "model/dsag_config.h"
#include "model/dsag_data.h"
#include "model/dsag_net.h"
#include "model/dsag_train.h"
#include "render/chart.h"
#include "render/renderer.h"

namespace dsag::cli {
namespace {

namespace fs = std::filesystem;

void CheckDevice(const std::string& device) {
  if (device != "cpu" && device.rfind("cuda", 0) != 0)
    throw core::UsageError("--device: expected cpu or cuda[:N], found " + device);
  if (device != "cpu" && !torch::cuda::is_available())
    throw core::UsageError("--device " + device + ": this build of libtorch sees no CUDA device");
  if (device != "cpu")
    throw core::UsageError("--device " + device + ": generator training on CUDA is not built yet (cpu only)");
}


// ---------------------------------------------------------------- train
struct TrainCli {
  std::string data, split = "xsub", config = "ntu_xpose", out, device = "cpu", init_from;
  std::vector<std::string> sets;
  int epochs = -1, seed = -1;
  bool resume = false, json = false, print_model = false;
  int num_classes = 120;
  int64_t memory_mb = 2048;
  std::string topology = "smplh52";
};

model::DsagConfig BindConfig(const TrainCli& c) {
  model::DsagConfig config;
  formats::ConfigBinder binder;
  config.Bind(&binder);
  std::string source;
  binder.LoadString(model::GeneratorConfigText(c.config, &source), source);
  for (const auto& s : c.sets) binder.Set(s, "--set");
  if (c.epochs >= 0) binder.Set("epochs=" + std::to_string(c.epochs), "--epochs");
  if (c.seed >= 0) binder.Set("seed=" + std::to_string(c.seed), "--seed");
  if (const std::string why = config.Check(); !why.empty())
    throw core::UsageError("generator config (" + source + "): " + why);
  return config;
}

int PrintModel(const TrainCli& c) {
  const model::DsagConfig config = BindConfig(c);
  if (c.num_classes < 1 || c.num_classes > 100000) throw core::UsageError("--num-classes must be in 1..100000");
  model::GeneratorInfo info;
  info.config = config;
  info.skeleton = core::SkeletonFromId(c.topology);
  info.class_names.resize(c.num_classes);
  const model::DsagShape shape = model::ShapeOf(info);
  model::DsagNet net(config, shape);
  int64_t buffers = 0;
  for (const auto& b : net->buffers()) buffers += b.numel();
  const int64_t state = static_cast<int64_t>(classifier::NamedState(*net).size());
  nlohmann::ordered_json j = {{"parameters", net->NumParameters()},
                              {"buffer_values", buffers},
                              {"state_dict_entries", state},
                              {"config", c.config},
                              {"topology", info.skeleton.Id()},
                              {"num_classes", c.num_classes},
                              {"frames", shape.frames},
                              {"actors", shape.actors},
                              {"body_joints", shape.body_joints},
                              {"hand_joints", shape.hand_joints},
                              {"feature", shape.feature()},
                              {"latent", shape.latent},
                              {"components", shape.components}};
  if (c.json) {
    PrintJson(j);
  } else {
    std::cout << fmt::format("DSAG ({}) on {}, {} classes\n", c.config, info.skeleton.Id(), c.num_classes)
              << fmt::format("  parameters  {}\n", net->NumParameters())
              << fmt::format("  streams     body {} joints{}\n", shape.body_joints,
                             shape.hand_joints ? fmt::format(", hands {} joints", shape.hand_joints) : std::string())
              << fmt::format("  input       ({}, {} steps, {} actors)\n", "N", shape.frames, shape.actors)
              << fmt::format("  latent      {} (encoder width {}), {} prior components\n", shape.latent,
                             shape.feature(), shape.components);
  }
  return kExitOk;
}

int Train(const TrainCli& c) {
  if (c.print_model) return PrintModel(c);
  CheckDevice(c.device);
  if (c.data.empty()) throw core::UsageError("--data is required (or --print-model)");
  if (c.out.empty()) throw core::UsageError("--out must name the run folder");
  const model::DsagConfig config = BindConfig(c);
  // Data-parallel under torchrun or SLURM (docs/MODEL.md): rank 0 alone
  // owns and writes the run folder; the other ranks read it for --resume.
  const core::LaunchInfo launch = core::LaunchInfoFromEnvironment();
  const bool main_rank = launch.rank == 0;
  if (main_rank && fs::exists(fs::path(c.out) / "last.pt") && !c.resume)
    throw core::UsageError("--out " + c.out + " holds a training run (last.pt); pass --resume to continue it, or another --out");
  std::optional<OutputGuard> guard;
  if (main_rank)
    guard.emplace(std::vector<GuardedOutput>{{c.out, "--out", /*folder=*/true}},
                  std::vector<GuardedInput>{{c.data, "--data"}, {c.init_from, "--init-from"},
                                                  {fs::exists(c.config) ? c.config : std::string(), "--config"}});
  // Every rank meets the others before reading data: a rank whose peers
  // never come leaves nothing behind.
  const std::shared_ptr<classifier::ProcessGroup> group = classifier::ProcessGroup::Join(launch);

  formats::SplitSelector split;
  if (!c.split.empty() && c.split != "all") {
    split = formats::ParseSplit(c.split);
    if (split.part == formats::SplitPart::kTest)
      throw core::UsageError("--split " + c.split + ": the generator trains on a training part, never on a test split");
    split.part = formats::SplitPart::kTrain;
  }
  const formats::DatasetReader reader(c.data);
  if (main_rank) MakeOutputFolder(c.out, "--out");  // after the data opened: no empty run folder for a typo
  model::TrainRequest r;
  model::SetTrainingData(reader, split, &r);
  r.config = config;
  r.out_dir = c.out;
  r.resume = c.resume;
  r.init_from = c.init_from;
  r.memory_bytes = static_cast<size_t>(c.memory_mb) << 20;
  spdlog::info("training DSAG ({}) on {} sequences of {} ({})", c.config, r.source.count, c.data, r.split);
  const fs::path dir(c.out);
  r.group = group;
  const model::TrainResult result = model::TrainGenerator(r, [&](const model::EpochRow&) {});
  if (!main_rank) return kExitOk;  // rank 0 reports
  WriteLossChart((dir / "loss.png").string(),
                 result.log);
  nlohmann::ordered_json report = {{"out", c.out},
                                   {"checkpoint", (dir / "last.pt").string()},
                                   {"sidecar", (dir / "last.json").string()},
                                   {"log", (dir / "train.csv").string()},
                                   {"chart", (dir / "loss.png").string()},
                                   {"samples", result.samples},
                                   {"parameters", result.parameters},
                                   {"epochs", static_cast<int>(result.log.size())},
                                   {"ranks", launch.world_size}};
  if (!result.log.empty()) {
    report["final_loss"] = result.log.back().loss;
    report["samples_per_second"] = result.log.back().samples_per_second;
  }
  if (c.json) {
    PrintJson(report);
  } else {
    std::cout << fmt::format("wrote {}: {} epochs on {} sequences", (dir / "last.pt").string(),
                             result.log.size(), result.samples);
    if (!result.log.empty()) std::cout << fmt::format(", final loss {:.4f}", result.log.back().loss);
    std::cout << "\n";
  }
  return kExitOk;
}

// ---------------------------------------------------------------- generate
struct GenerateCli {
  std::string checkpoint, out, like, split = "xsub:test", lengths = "decoder";
  std::vector<std::string> classes;
  int per_class = 0, batch_size = 100, replications = 1;
  int64_t seed = 0;
  bool json = false;
};

// Replication r's seed: the seed itself for r = 0, then a Weyl sequence.
uint64_t ReplicationSeed(uint64_t seed, int r) {
  return seed + static_cast<uint64_t>(r) * 0x9E3779B97F4A7C15ull;
}

int Generate(const GenerateCli& c) {
  if (c.out.empty()) throw core::UsageError("--out must name the generated set (.h5)");
  const OutputGuard guard({{c.out, "--out"}}, {{c.checkpoint, "--checkpoint"}, {c.like, "--like"}});
  if ((c.per_class > 0) == !c.like.empty())
    throw core::UsageError("give one of --per-class N or --like DATASET (with --split)");
  if (c.lengths == "like" && c.like.empty())
    throw core::UsageError("--lengths like takes each length from --like DATASET's split; give --like");
  const model::LoadedGenerator g = model::LoadGenerator(c.checkpoint);
  const auto& info = g.info;
  const int C = static_cast<int>(info.class_names.size());
  // --classes: names or source ids of the generator's classes.
  std::vector<bool> chosen(C, c.classes.empty());
  for (const std::string& want : c.classes) {
    bool found = false;
    for (int k = 0; k < C; ++k)
      if (info.class_names[k] == want || std::to_string(info.class_source_ids[k]) == want) chosen[k] = found = true;
    if (!found) throw core::UsageError("--classes " + want + ": not a class (name or source id) of " + c.checkpoint);
  }
  std::vector<int> labels, lengths;  // lengths: with --lengths like, one per label
  if (c.per_class > 0) {
    if (c.per_class > 1000000) throw core::UsageError("--per-class must be at most 1000000");
    for (int k = 0; k < C; ++k)
      if (chosen[k]) labels.insert(labels.end(), c.per_class, k);
  } else {
    formats::SplitSelector s = formats::ParseSplit(c.split);
    if (s.part == formats::SplitPart::kAll) s.part = formats::SplitPart::kTest;
    const formats::DatasetReader reader(c.like);
    const auto items = formats::SelectSplit(reader.metadata(), s.name, s.part, c.like);
    for (int64_t i : items) {
      const int l = reader.metadata()[i].label;
      const int id = reader.class_source_ids()[l];
      int k = -1;
      for (int q = 0; q < C; ++q)
        if (id >= 0 ? info.class_source_ids[q] == id : info.class_names[q] == reader.class_names()[l]) k = q;
      if (k < 0)
        throw core::InputError(c.like, "/classes",
                               "class '" + reader.class_names()[l] + "' is not a class of the generator " + c.checkpoint);
      if (chosen[k]) {
        labels.push_back(k);
        lengths.push_back(static_cast<int>(reader.metadata()[i].num_frames));
      }
    }
    // By class, each class's lengths in the split's order.
    std::vector<size_t> order(labels.size());
    std::iota(order.begin(), order.end(), size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return labels[a] < labels[b]; });
    std::vector<int> sorted_labels, sorted_frames;
    for (size_t i : order) {
      sorted_labels.push_back(labels[i]);
      sorted_frames.push_back(lengths[i]);
    }
    labels = std::move(sorted_labels);
    lengths = c.lengths == "like" ? std::move(sorted_frames) : std::vector<int>{};
  }
  if (labels.empty()) throw core::UsageError("nothing to generate (no class chosen)");
  if (static_cast<int64_t>(labels.size()) * c.replications > 100000000)
    throw core::UsageError(fmt::format("{} sequences x {} replications: at most 100000000 in one set",
                                       labels.size(), c.replications));
  core::Dataset ds;
  ds.skeleton = info.skeleton;
  ds.class_names = info.class_names;
  ds.class_source_ids = info.class_source_ids;
  // Replication r has its own seed (r = 0: --seed itself, so its sequences
  // are those of a run without --replications), numbers its rows r + 1 in
  // the replication column and prefixes their names with rNN_.
  for (int r = 0; r < c.replications; ++r) {
    model::GenerateRequest req;
    req.labels = labels;
    req.frames = lengths;
    req.seed = ReplicationSeed(static_cast<uint64_t>(c.seed), r);
    req.batch_size = c.batch_size;
    std::vector<core::Sequence> part = model::Generate(g, req);
    for (core::Sequence& q : part) {
      if (c.replications > 1) {
        q.replication = r + 1;
        q.name = fmt::format("r{:02d}_{}", r + 1, q.name);
      }
      ds.sequences.push_back(std::move(q));
    }
  }
  const std::string cfg = fmt::format("checkpoint: {}\nseed: {}\nreplications: {}\nsequences: {}\n{}", c.checkpoint,
                                      c.seed, c.replications, ds.sequences.size(),
                                      c.like.empty() ? fmt::format("per_class: {}\n", c.per_class)
                                                     : fmt::format("like: {}\nsplit: {}\nlengths: {}\n", c.like,
                                                                   c.split, c.lengths));
  ds.provenance = core::MakeProvenance("generated", "dsag generate --checkpoint " + c.checkpoint, cfg);
  formats::WriteDataset(c.out, ds);
  int64_t frames = 0;
  for (const auto& q : ds.sequences) frames += q.num_frames;
  const nlohmann::ordered_json report = {{"out", c.out}, {"sequences", ds.sequences.size()},
                                         {"frames", frames}, {"classes", std::count(chosen.begin(), chosen.end(), true)},
                                         {"replications", c.replications}, {"seed", c.seed}};
  if (c.json)
    PrintJson(report);
  else
    std::cout << fmt::format("wrote {}: {} sequences, {} frames{}\n", c.out, ds.sequences.size(), frames,
                             c.replications > 1 ? fmt::format(", {} replications", c.replications) : "");
  return kExitOk;
}

}  // namespace

void WriteLossChart(const std::string& path, const std::vector<model::EpochRow>& log) {
  if (log.empty()) return;
  std::vector<render::Series> series;
  render::Series total{"loss", {}, {}};
  for (const auto& e : log) {
    total.x.push_back(e.epoch);
    total.y.push_back(e.loss);
  }
  series.push_back(total);
  for (const auto& [name, first] : log[0].terms) {
    render::Series s{name, {}, {}};
    bool drawn = false;
    for (const auto& e : log) {
      s.x.push_back(e.epoch);
      // NaN where absent; LineChart skips it, and 0, which a log axis has no place for.
      const double v = e.Term(name);
      s.y.push_back(v);
      drawn = drawn || (v > 0 && std::isfinite(v));
    }
    // E.g. "leg" on a corpus without leg classes: say why there is no line.
    if (!drawn) s.name += " (0, not drawn)";
    series.push_back(s);
  }
  // The static-pose reference: a "3d" term far above it is the plateau.
  render::Series still{"3d of static poses", {}, {}};
  for (const auto& e : log) {
    still.x.push_back(e.epoch);
    still.y.push_back(e.static_3d);
  }
  series.push_back(still);
  render::ChartOptions chart;
  chart.title = "DSAG training loss (terms unweighted)";
  chart.x_label = "epoch";
  chart.log_y = true;
  render::WriteImage(path, render::LineChart(series, chart));
}

int RunTrain(int argc, char** argv) {
  CLI::App app("Train the DSAG generator on a dataset's training split", "dsag train");
  CommonOptions common;
  TrainCli c;
  AddCommonOptions(&app, &common);
  app.add_option("--data", c.data, "Dataset .h5 (with rotations)");
  app.add_option("--split", c.split, "xsub | xset | NAME[:train], or all")->capture_default_str();
  std::string names;
  for (const auto& b : model::BuiltinConfigs()) names += std::string(names.empty() ? "" : ", ") + b.name;
  app.add_option("--config", c.config, "YAML config file or a built-in (" + names + ")")->capture_default_str();
  app.add_option("--set", c.sets, "key=value config overrides (repeatable)");
  app.add_option("--epochs", c.epochs, "Epochs (default: the config's)")->default_str("");
  app.add_option("--seed", c.seed, "Seed (default: the config's)")->default_str("");
  app.add_option("--device", c.device, "cpu | cuda[:N]")->capture_default_str();
  app.add_option("--init-from", c.init_from, "A state_dict .pt to start from (e.g. the release's, re-saved)");
  app.add_option("--out", c.out, "Run folder (last.pt, last.json, train.csv, loss.png)");
  app.add_flag("--resume", c.resume, "Continue the run in --out");
  app.add_option("--memory-mb", c.memory_mb,
                 "Training motion kept in memory up to this size (at most half the machine's memory); a larger "
                 "training part is read from --data for every batch (same weights either way)")
      ->capture_default_str()
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 24));
  app.add_flag("--print-model", c.print_model, "Print the network's size for --config and stop (no data)");
  app.add_option("--num-classes", c.num_classes, "With --print-model: classes")->capture_default_str();
  app.add_option("--topology", c.topology, "With --print-model: skeleton")->capture_default_str();
  app.add_flag("--json", c.json, "Print one JSON object");
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    return Train(c);
  });
}

int RunGenerate(int argc, char** argv) {
  CLI::App app("Sample a trained DSAG generator into a generated set (.h5)", "dsag generate");
  CommonOptions common;
  GenerateCli c;
  AddCommonOptions(&app, &common);
  app.add_option("--checkpoint", c.checkpoint, "RUN/last.pt of dsag train")->required();
  app.add_option("--out", c.out, "Generated set .h5 (dataset schema, source=generated)")->required();
  app.add_option("--per-class", c.per_class, "Sequences per class (default: none; give it or --like)")->default_str("");
  app.add_option("--like", c.like, "Dataset whose split part's class counts to match");
  app.add_option("--split", c.split, "With --like: xsub:test | xset:test | NAME[:part]")->capture_default_str();
  app.add_option("--lengths", c.lengths,
                 "decoder: each length from the generator's duration curve; like: the length of its "
                 "counterpart in --like's split (as ACTOR and MDM score)")
      ->capture_default_str()
      ->check(CLI::IsMember({"decoder", "like"}));
  app.add_option("--classes", c.classes, "Only these classes (names or source ids)")->delimiter(',');
  app.add_option("--seed", c.seed, "Seed")->capture_default_str()->check(WholeAtLeast(0));
  app.add_option("--replications", c.replications,
                 "Independent sets of the same classes and counts, one per score replication "
                 "(metrics score draws replication r from set r)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--batch-size", c.batch_size, "Sequences per decoder pass")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_flag("--json", c.json, "Print one JSON object");
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    return Generate(c);
  });
}

int RunExportModel(int argc, char** argv) {
  CLI::App app("Write a generator checkpoint's weights as a plain PyTorch state_dict", "dsag export-model");
  CommonOptions common;
  std::string in, out;
  AddCommonOptions(&app, &common);
  app.add_option("checkpoint", in, "RUN/last.pt of dsag train")->required();
  app.add_option("--out", out, "state_dict .pt (torch.load; the release's Model loads it)")->required();
  bool json = false;
  AddJsonFlag(&app, &json);
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    const OutputGuard guard({{out, "--out"}}, {{in, "CHECKPOINT"}});
    model::LoadedGenerator g = model::LoadGenerator(in);
    const auto bytes = formats::SerializeTorchStateDict(classifier::ExportState(*g.net));
    formats::WriteFileAtomic(out, bytes.data(), bytes.size());
    const nlohmann::ordered_json report = {{"out", out},
                                           {"tensors", classifier::NamedState(*g.net).size()},
                                           {"parameters", g.net->NumParameters()},
                                           {"bytes", bytes.size()}};
    PrintSummary(report, json, "dsag export-model: wrote " + out);
    return kExitOk;
  });
}

}  // namespace dsag::cli
