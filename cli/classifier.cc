// dsag classifier describe|train|eval|features|import|export: the built-in
// skeleton classifier (docs/CLASSIFIER.md).
#include <fmt/core.h>
#include <spdlog/spdlog.h>
#include <torch/cuda.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>

#include "classifier/arch.h"
#include "classifier/checkpoint.h"
#include "classifier/ctrgcn.h"
#include "classifier/distributed.h"
#include "classifier/graph.h"
#include "classifier/train.h"
#include "cli/canonical_options.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/output_guard.h"
#include "core/error.h"
#include "core/launcher.h"
#include "core/skeleton.h"
#include "core/version.h"
#include "formats/config.h"
#include "formats/dataset.h"
#include "formats/npy.h"
#include "formats/split.h"
#include "formats/torch_state_dict.h"
#include "render/chart.h"
#include "render/renderer.h"

namespace dsag::cli {
namespace {

using classifier::ClassifierInfo;
using classifier::LoadedClassifier;
using classifier::MotionSet;

// ---------------------------------------------------------------- describe
struct DescribeOptions {
  std::string arch = "ctrgcn-lite";
  std::string topology = "smplh52";
  int num_classes = 120;
  bool json = false;
};

int Describe(const DescribeOptions& o) {
  const core::Skeleton skeleton = core::SkeletonFromId(o.topology);
  const classifier::ArchSpec spec = classifier::SpecFromName(o.arch);
  if (o.num_classes < 1) throw core::UsageError("--num-classes must be at least 1");
  ClassifierInfo info;
  info.spec = spec;
  info.skeleton = skeleton;
  info.class_names.assign(o.num_classes, "");
  const classifier::Network model = classifier::MakeNetwork(info);
  int64_t buffers = 0;
  for (const auto& b : model->buffers()) buffers += b.numel();
  nlohmann::ordered_json j;
  j["arch"] = spec.arch;
  j["topology"] = skeleton.Id();
  j["joints"] = skeleton.num_joints();
  j["num_classes"] = o.num_classes;
  j["parameters"] = model->NumParameters();
  j["buffer_values"] = buffers;
  j["macs_per_sample"] = model->MacsPerSample();
  j["input"] = {3, spec.window, skeleton.num_joints(), spec.num_person};
  j["channels"] = spec.channels;
  j["strides"] = spec.strides;
  j["features"] = spec.FeatureDim();
  if (spec.IsGru()) {
    j["gru_layers"] = spec.channels.size();
    j["gru_input"] = 3 * skeleton.num_joints() * spec.num_person;
    j["hidden_init"] = spec.hidden_init;
  }
  if (o.json) {
    PrintJson(j);
  } else {
    std::cout << fmt::format("{} on {} ({} joints), {} classes\n", spec.arch, skeleton.Id(),
                             skeleton.num_joints(), o.num_classes)
              << fmt::format("  parameters      {}\n", model->NumParameters())
              << fmt::format("  MACs per sample {:.3f} G\n", model->MacsPerSample() / 1e9)
              << fmt::format("  input           (N, 3, {}, {}, {})\n", spec.window,
                             skeleton.num_joints(), spec.num_person)
              << fmt::format("  features        {}\n", spec.FeatureDim());
  }
  return kExitOk;
}

// ---------------------------------------------------------------- shared
formats::SplitSelector SplitOrAll(const std::string& text, formats::SplitPart default_part) {
  if (text.empty() || text == "all") return {};
  formats::SplitSelector s = formats::ParseSplit(text);
  if (s.part == formats::SplitPart::kAll) s.part = default_part;
  return s;
}

void CheckOutputPath(const std::string& out, const char* option) {
  if (out.empty()) throw core::UsageError(std::string(option) + " must name a file");
  const std::filesystem::path p(out);
  if (p.extension() != ".pt")
    throw core::UsageError(std::string(option) + " " + out +
                           ": a classifier is written as NAME.pt (weights) + NAME.json (sidecar)");
  // A missing folder is refused by the OutputGuard that follows.
}

nlohmann::ordered_json EvaluationJson(const classifier::Evaluation& e, const ClassifierInfo& info) {
  nlohmann::ordered_json per_class = nlohmann::ordered_json::array();
  for (size_t c = 0; c < e.per_class_total.size(); ++c) {
    if (e.per_class_total[c] == 0) continue;
    per_class.push_back({{"class", info.class_names[c]},
                         {"source_id", info.class_source_ids[c]},
                         {"n", e.per_class_total[c]},
                         {"accuracy", static_cast<double>(e.per_class_correct[c]) / e.per_class_total[c]}});
  }
  return {{"n", e.n}, {"top1", JsonNumber(e.top1)}, {"top5", JsonNumber(e.top5)}, {"per_class", per_class}};
}

std::vector<int> Truth(const MotionSet& set, const std::vector<int>& class_of_label) {
  std::vector<int> t(set.size());
  for (int64_t i = 0; i < set.size(); ++i) t[i] = class_of_label[set.label(i)];
  return t;
}

// ---------------------------------------------------------------- train
struct TrainCli {
  std::string data, split = "xsub", config, out, device = "cpu";
  std::vector<std::string> sets;
  int epochs = -1, seed = -1;
  double val_fraction = -1;
  std::string arch;
  bool resume = false, json = false;
};

int Train(const TrainCli& c) {
  if (c.device != "cpu" && c.device.rfind("cuda", 0) != 0)
    throw core::UsageError("--device: expected cpu or cuda[:N], found " + c.device);
  if (c.device != "cpu" && !torch::cuda::is_available())
    throw core::UsageError("--device " + c.device + ": this build of libtorch sees no CUDA device");
  if (c.device != "cpu")
    throw core::UsageError("--device " + c.device + ": training on CUDA is not implemented yet (cpu only)");
  CheckOutputPath(c.out, "--out");
  // Data-parallel under torchrun or SLURM (docs/MODEL.md): rank 0 alone
  // owns and writes the outputs; the others read them for --resume.
  const core::LaunchInfo launch = core::LaunchInfoFromEnvironment();
  std::optional<OutputGuard> guard;
  if (launch.rank == 0)
    guard.emplace(std::vector<GuardedOutput>{{c.out, "--out"}},
                  std::vector<GuardedInput>{{c.data, "--data"}, {c.config, "--config"}});
  classifier::TrainOptions o;
  formats::ConfigBinder binder;
  o.Bind(&binder);
  const std::string config = c.config.empty() ? std::string() : c.config;
  if (!config.empty()) binder.LoadFile(config);
  for (const auto& s : c.sets) binder.Set(s, "--set");
  if (!c.arch.empty()) o.arch = c.arch;
  if (c.epochs >= 0) o.epochs = c.epochs;
  if (c.seed >= 0) o.seed = c.seed;
  if (c.val_fraction >= 0) o.val_fraction = c.val_fraction;
  if (const std::string why = o.Check(); !why.empty()) throw core::UsageError("classifier config: " + why);
  const std::string yaml = binder.Dump();

  const formats::SplitSelector split = SplitOrAll(c.split, formats::SplitPart::kTrain);
  if (split.part == formats::SplitPart::kTest)
    throw core::UsageError("--split " + c.split + ": a classifier trains on a training part, never on a test split");
  const MotionSet train_set(c.data, split);
  const std::shared_ptr<classifier::ProcessGroup> group = classifier::ProcessGroup::Join(launch);
  spdlog::info("training {} on {} sequences of {} ({})", o.arch, train_set.size(), c.data,
               split.name.empty() ? std::string("all") : split.ToString());
  const classifier::TrainSummary summary =
      classifier::TrainClassifier(train_set, o, c.out, c.resume, yaml, nullptr, group);
  if (!group->is_main()) return kExitOk;  // rank 0 tests and reports

  // Test accuracy of the best and the last epoch, for the sidecar.
  const std::string stem = classifier::RunStem(c.out);
  nlohmann::ordered_json report;
  report["out"] = c.out;
  report["arch"] = o.arch;
  report["train_samples"] = summary.train_samples;
  report["ranks"] = launch.world_size;
  report["val_samples"] = summary.val_samples;
  report["epochs"] = o.epochs;
  report["best_epoch"] = summary.best_epoch;
  report["best_val_accuracy"] = JsonNumber(summary.best_val_accuracy);
  report["dropped_classes"] = summary.dropped_classes;
  if (!split.name.empty()) {
    formats::SplitSelector test = split;
    test.part = formats::SplitPart::kTest;
    std::unique_ptr<MotionSet> test_set;
    try {
      test_set = std::make_unique<MotionSet>(c.data, test);
    } catch (const core::InputError& e) {
      spdlog::warn("no test accuracy: {}", e.what());
    }
    if (test_set) {
      // Test sequences of a class the network never saw count as wrong.
      for (const std::string& which : {std::string("best"), std::string("last")}) {
        if (which == "last" && o.epochs == 0) continue;
        const std::string path = which == "best" ? c.out : stem + ".last.pt";
        LoadedClassifier clf = classifier::LoadClassifier(path);
        const std::vector<int> map =
            classifier::MatchClasses(clf.info, *test_set, path, /*allow_unknown=*/true);
        const classifier::Inference inf =
            classifier::RunInference(*clf.model, clf.info.transform, *test_set, map);
        const classifier::Evaluation ev = classifier::Evaluate(inf, Truth(*test_set, map));
        report[which + "_test_top1"] = JsonNumber(ev.top1);
        report["test_samples"] = ev.n;
      }
      // Both sidecars carry both numbers.
      for (const std::string& path : {c.out, stem + ".last.pt"}) {
        if (path != c.out && o.epochs == 0) continue;
        LoadedClassifier clf = classifier::LoadClassifier(path);
        clf.info.results["test_split"] = test.ToString();
        clf.info.results["test_samples"] = report["test_samples"];
        clf.info.results["best_test_top1"] = report["best_test_top1"];
        if (report.contains("last_test_top1")) clf.info.results["last_test_top1"] = report["last_test_top1"];
        classifier::SaveClassifier(path, *clf.model, clf.info);
      }
    }
  }
  if (!summary.log.empty()) {
    std::vector<render::Series> series(3);
    series[0].name = "train loss";
    series[1].name = "train accuracy";
    series[2].name = "val accuracy";
    for (const auto& e : summary.log) {
      for (auto& s : series) s.x.push_back(e.epoch);
      series[0].y.push_back(e.train_loss);
      series[1].y.push_back(e.train_accuracy);
      series[2].y.push_back(e.val_accuracy);
    }
    render::ChartOptions chart;
    chart.title = "classifier training: " + o.arch;
    chart.x_label = "epoch";
    render::WriteImage(stem + ".curves.png", render::LineChart(series, chart));
    report["log"] = stem + ".log.csv";
    report["curves"] = stem + ".curves.png";
  }
  if (c.json) {
    PrintJson(report);
  } else {
    std::cout << fmt::format("wrote {} (+ {}): best epoch {} of {}, val accuracy {:.3f}", c.out,
                             classifier::SidecarPath(c.out), summary.best_epoch, o.epochs,
                             summary.best_val_accuracy);
    if (report.contains("best_test_top1") && report["best_test_top1"].is_number())
      std::cout << fmt::format(", test top-1 {:.3f}", report["best_test_top1"].get<double>());
    std::cout << "\n";
  }
  return kExitOk;
}

// ---------------------------------------------------------------- eval / features
struct EvalCli {
  std::string data, split = "xsub", model, out, features, logits, labels, lengths;
  CanonicalOptions canonical;  // --up, --units of NumPy joints
  bool json = false;
  bool split_given = false;
};

// The set to evaluate: a dataset's split (test part unless named), or NumPy
// joints with their labels, whose numbers index the classifier's classes.
MotionSet OpenEvalSet(const EvalCli& c, const ClassifierInfo& info) {
  if (formats::DetectMotionFile(c.data) == formats::MotionFileKind::kDataset) {
    formats::SplitSelector split = SplitOrAll(c.split, formats::SplitPart::kTest);
    if (!c.split_given && !split.name.empty()) {
      // A file without splits (a generated set) is read whole unless a split
      // is asked for by name.
      const formats::DatasetReader reader(c.data);
      const auto& meta = reader.metadata();
      if (std::all_of(meta.begin(), meta.end(), [](const core::Sequence& s) { return s.splits.empty(); })) {
        spdlog::info("{} has no splits (a generated set?): every sequence", c.data);
        split = formats::SplitSelector{};
      }
    }
    return MotionSet::Open({c.data, split, c.labels, c.lengths, "--data", /*key=*/"", /*labels_optional=*/false});
  }
  if (c.split_given)
    throw core::UsageError("--split: " + c.data + " is NumPy, which has no splits");
  MotionSet set = MotionSet::Open(
      {c.data, {}, c.labels, c.lengths, "--data", /*key=*/"", /*labels_optional=*/false});
  set.AdoptClassTable(info.class_names, info.class_source_ids, "the classifier " + c.model);
  ApplyCanonical(&set, c.canonical);
  return set;
}

int Eval(const EvalCli& c) {
  std::vector<GuardedOutput> outputs;
  if (!c.out.empty()) outputs.push_back({c.out, "--out", /*folder=*/true});
  const OutputGuard guard(outputs, {{c.data, "--data"}, {c.model, "--model"}, {c.labels, "--labels"},
                                    {c.lengths, "--lengths"}});
  LoadedClassifier clf = classifier::LoadClassifier(c.model);
  const MotionSet set = OpenEvalSet(c, clf.info);
  const std::vector<int> class_of_label = classifier::MatchClasses(clf.info, set, c.model);
  const classifier::Inference inf =
      classifier::RunInference(*clf.model, clf.info.transform, set, class_of_label);
  const classifier::Evaluation e = classifier::Evaluate(inf, Truth(set, class_of_label));
  nlohmann::ordered_json j = EvaluationJson(e, clf.info);
  j["data"] = c.data;
  j["split"] = c.split;
  j["model"] = c.model;
  if (!c.out.empty()) {
    MakeOutputFolder(c.out, "--out");
    std::string csv = "truth\\predicted";
    for (const auto& n : clf.info.class_names) csv += "," + n;
    csv += "\n";
    std::string per = "class,source_id,n,correct,accuracy\n";
    std::vector<std::string> names;
    std::vector<double> acc;
    for (int t = 0; t < inf.classes; ++t) {
      csv += clf.info.class_names[t];
      for (int p = 0; p < inf.classes; ++p) csv += "," + std::to_string(e.confusion[t * inf.classes + p]);
      csv += "\n";
      if (e.per_class_total[t] == 0) continue;
      const double a = static_cast<double>(e.per_class_correct[t]) / e.per_class_total[t];
      per += fmt::format("{},{},{},{},{:.6f}\n", clf.info.class_names[t], clf.info.class_source_ids[t],
                         e.per_class_total[t], e.per_class_correct[t], a);
      names.push_back(clf.info.class_names[t]);
      acc.push_back(a);
    }
    formats::WriteFileAtomic(c.out + "/confusion.csv", csv);
    formats::WriteFileAtomic(c.out + "/per_class.csv", per);
    render::ChartOptions chart;
    chart.title = fmt::format("per-class top-1 ({} sequences, top-1 {:.3f})", e.n, e.top1);
    chart.y_label = "accuracy";
    chart.width = std::max(800, 28 * static_cast<int>(names.size()) + 160);
    render::WriteImage(c.out + "/per_class.png", render::BarChart(names, acc, chart));
    j["outputs"] = {c.out + "/confusion.csv", c.out + "/per_class.csv", c.out + "/per_class.png"};
  }
  if (c.json) {
    PrintJson(j);
  } else {
    std::cout << fmt::format("{} sequences: top-1 {:.4f}, top-5 {:.4f}\n", e.n, e.top1, e.top5);
  }
  return kExitOk;
}

int Features(const EvalCli& c) {
  if (c.features.empty()) throw core::UsageError("--out must name the features .npy file");
  std::vector<GuardedOutput> outputs = {{c.features, "--out"}};
  if (!c.logits.empty()) outputs.push_back({c.logits, "--logits"});
  const OutputGuard guard(outputs, {{c.data, "--data"}, {c.model, "--model"}, {c.labels, "--labels"},
                                    {c.lengths, "--lengths"}});
  LoadedClassifier clf = classifier::LoadClassifier(c.model);
  const MotionSet set = OpenEvalSet(c, clf.info);
  const std::vector<int> class_of_label = classifier::MatchClasses(clf.info, set, c.model);
  const classifier::Inference inf =
      classifier::RunInference(*clf.model, clf.info.transform, set, class_of_label);
  formats::WriteNpy(c.features, formats::NpyArray::FromFloat({inf.n, inf.dim}, inf.features));
  if (!c.logits.empty())
    formats::WriteNpy(c.logits, formats::NpyArray::FromFloat({inf.n, inf.classes}, inf.logits));
  nlohmann::ordered_json j = {{"n", inf.n}, {"dim", inf.dim}, {"features", c.features}};
  if (!c.logits.empty()) j["logits"] = c.logits;
  if (c.json) PrintJson(j);
  else std::cout << fmt::format("wrote {} ({} x {})\n", c.features, inf.n, inf.dim);
  return kExitOk;
}

// ---------------------------------------------------------------- import / export
struct ImportCli {
  std::string pytorch, topology, classes_from, out, arch = "ctrgcn", key;
  int first_source_id = 1;
  int window = 0;  // 0: the architecture's
  // The input the weights were trained with (InputTransform): dsag's
  // defaults turn both on; CTR-GCN's and action2motion's own have neither.
  bool face_front = false, hands_from_wrist = false;
  bool json = false;
};

const formats::TorchTensor* FindTensor(const std::vector<formats::TorchTensor>& tensors,
                                       const std::string& name) {
  for (const auto& t : tensors)
    if (t.name == name) return &t;
  return nullptr;
}

// An action2motion GRU's shape read off its state_dict: layers (the
// recurrent.weight_hh_l<k> present), hidden width, the tanh layer's width,
// and actors from the input width (3 · joints · actors).
void ShapeGruFromState(const std::vector<formats::TorchTensor>& tensors, const std::string& source,
                       const core::Skeleton& skeleton, classifier::ArchSpec* spec) {
  const formats::TorchTensor* ih = FindTensor(tensors, "recurrent.weight_ih_l0");
  const formats::TorchTensor* hh = FindTensor(tensors, "recurrent.weight_hh_l0");
  const formats::TorchTensor* l1 = FindTensor(tensors, "linear1.weight");
  if (ih == nullptr || hh == nullptr || ih->shape.size() != 2 || hh->shape.size() != 2 || hh->shape[0] % 3 != 0)
    throw core::InputError(source, "recurrent.weight_ih_l0",
                           "missing or not 2-D: expected action2motion's MotionDiscriminator "
                           "(recurrent = nn.GRU, linear1, linear2)");
  if (l1 == nullptr || l1->shape.size() != 2)
    throw core::InputError(source, "linear1.weight", "missing or not 2-D: expected (features, hidden)");
  int layers = 0;
  while (FindTensor(tensors, "recurrent.weight_hh_l" + std::to_string(layers))) ++layers;
  const int hidden = static_cast<int>(hh->shape[0] / 3);  // (3·hidden, hidden): gates r, z, n
  const int64_t width = ih->shape[1], per_actor = 3 * skeleton.num_joints();
  if (width % per_actor != 0 || width / per_actor < 1 || width / per_actor > 8)
    throw core::InputError(source, "recurrent.weight_ih_l0",
                           fmt::format("reads {} values per frame; {} has {} joints, so expected a multiple "
                                       "of {} (3 per joint and actor): is --topology right?",
                                       width, skeleton.Id(), skeleton.num_joints(), per_actor));
  spec->channels.assign(layers, hidden);
  spec->features = static_cast<int>(l1->shape[0]);
  spec->num_person = static_cast<int>(width / per_actor);
  if (const std::string why = spec->Check(); !why.empty()) throw core::InputError(source, "recurrent", why);
}

int Import(const ImportCli& c) {
  CheckOutputPath(c.out, "--out");
  const OutputGuard guard({{c.out, "--out"}},
                          {{c.pytorch, "--pytorch"}, {c.classes_from, "--classes-from"}});
  const std::vector<formats::TorchTensor> tensors =
      formats::ReadTorchStateDict(c.pytorch, formats::TorchReadOptions{c.key});
  ClassifierInfo info;
  info.spec = classifier::SpecFromName(c.arch);
  info.skeleton = core::SkeletonFromId(c.topology);
  if (c.window != 0) {
    if (c.window < 8 || c.window > 4096) throw core::UsageError("--window must be in 8..4096");
    info.spec.window = c.window;
  }
  if (info.spec.IsGru()) ShapeGruFromState(tensors, c.pytorch, info.skeleton, &info.spec);
  const std::string last_layer = info.spec.IsGru() ? "linear2.weight" : "fc.weight";
  const formats::TorchTensor* fc = FindTensor(tensors, last_layer);
  if (fc == nullptr || fc->shape.size() != 2)
    throw core::InputError(c.pytorch, last_layer,
                           "missing or not 2-D: expected " + c.arch + "'s final layer (classes, features)");
  const int rows = static_cast<int>(fc->shape[0]);
  info.transform = classifier::TransformForArch(info.spec, info.skeleton);
  info.transform.face_front = c.face_front;
  info.transform.hands_from_wrist = c.hands_from_wrist;
  if (const std::string why = info.transform.Check(); !why.empty())
    throw core::UsageError("--face-front/--hands-from-wrist: " + why + " (" + info.skeleton.Id() + ")");
  // Row r of the network is source id r + first_source_id (NTU: action r + 1).
  const formats::DatasetReader reader(c.classes_from);
  std::vector<std::string> names(rows);
  std::vector<bool> named(rows, false);
  for (size_t k = 0; k < reader.class_names().size(); ++k) {
    const int id = reader.class_source_ids()[k];
    const int row = id - c.first_source_id;
    if (id < 0 || row < 0 || row >= rows)
      throw core::InputError(c.classes_from, "/classes",
                             fmt::format("class '{}' (source id {}) has no row in {}'s {} outputs "
                                         "(row = source id - {})",
                                         reader.class_names()[k], id, c.pytorch, rows, c.first_source_id));
    names[row] = reader.class_names()[k];
    named[row] = true;
  }
  for (int r = 0; r < rows; ++r) {
    info.class_names.push_back(named[r] ? names[r] : fmt::format("source_id_{}", r + c.first_source_id));
    info.class_source_ids.push_back(r + c.first_source_id);
  }
  info.dsag_version = core::Version();
  info.training = {{"imported_from", c.pytorch}, {"first_source_id", c.first_source_id}};
  const classifier::Network model = classifier::MakeNetwork(info);
  classifier::ImportState(*model, tensors, c.pytorch);
  model->eval();
  classifier::SaveClassifier(c.out, *model, info);
  nlohmann::ordered_json j = {{"out", c.out}, {"sidecar", classifier::SidecarPath(c.out)},
                              {"tensors", tensors.size()}, {"classes", rows},
                              {"named_classes", reader.class_names().size()}};
  if (c.json) PrintJson(j);
  else std::cout << fmt::format("wrote {} ({} tensors, {} classes)\n", c.out, tensors.size(), rows);
  return kExitOk;
}

int Export(const std::string& model_path, const std::string& out, bool json) {
  if (out.empty()) throw core::UsageError("--out must name the state_dict file to write");
  const OutputGuard guard({{out, "--out"}}, {{model_path, "MODEL"}});
  LoadedClassifier clf = classifier::LoadClassifier(model_path);
  const std::vector<uint8_t> bytes =
      formats::SerializeTorchStateDict(classifier::ExportState(*clf.model));
  formats::WriteFileAtomic(out, bytes.data(), bytes.size());
  // The state_dict holds the weights, not the input transform: say what an
  // import must be told to read inputs as this classifier does.
  std::string flags;
  if (clf.info.transform.face_front) flags += " --face-front";
  if (clf.info.transform.hands_from_wrist) flags += " --hands-from-wrist";
  nlohmann::ordered_json j = {{"out", out}, {"bytes", bytes.size()}, {"import_flags", flags.empty() ? "" : flags.substr(1)}};
  if (json) PrintJson(j);
  else
    std::cout << fmt::format("wrote {} ({} bytes): torch.load it, then load_state_dict(strict=True){}\n", out,
                             bytes.size(),
                             flags.empty() ? "" : "; its input transform needs `dsag classifier import" + flags + "`");
  return kExitOk;
}

}  // namespace

int RunClassifier(int argc, char** argv) {
  CLI::App app("The built-in skeleton classifiers (CTR-GCN, action2motion's GRU; libtorch): docs/CLASSIFIER.md",
               "dsag classifier");
  app.require_subcommand(1);
  CommonOptions common;
  AddCommonOptions(&app, &common);

  DescribeOptions describe;
  CLI::App* d = app.add_subcommand("describe", "Shape, parameter count and cost of an architecture");
  d->add_option("--arch", describe.arch, "ctrgcn | ctrgcn-lite | a2m-gru")->capture_default_str();
  d->add_option("--topology", describe.topology, "smplh52 | smplx55 | smpl24 | ntu25 | h36m32")->capture_default_str();
  d->add_option("--num-classes", describe.num_classes, "Output classes")->capture_default_str();
  d->add_flag("--json", describe.json, "Print one JSON object");
  AddCommonOptions(d, &common);

  TrainCli train;
  CLI::App* t = app.add_subcommand("train", "Train on a dataset's training split");
  t->add_option("--data", train.data, "Dataset .h5")->required();
  t->add_option("--split", train.split, "xsub | xset | NAME[:train], or all")->capture_default_str();
  t->add_option("--arch", train.arch, "ctrgcn | ctrgcn-lite | a2m-gru (default: the config's, ctrgcn-lite)");
  t->add_option("--config", train.config, "YAML config (configs/classifier.yaml)");
  t->add_option("--set", train.sets, "key=value config overrides (repeatable)");
  t->add_option("--epochs", train.epochs, "Epochs (0: write the initialised network; default: the config's)")->default_str("");
  t->add_option("--seed", train.seed, "Seed (default: the config's, 0)")->default_str("");
  t->add_option("--val-fraction", train.val_fraction, "Training samples held out to pick the best epoch (default: the config's, 0.1)")->default_str("");
  t->add_option("--device", train.device, "cpu | cuda[:N]")->capture_default_str();
  t->add_option("--out", train.out, "Output classifier NAME.pt (+ NAME.json)")->required();
  t->add_flag("--resume", train.resume, "Continue from NAME.last.pt");
  t->add_flag("--json", train.json, "Print one JSON object");
  AddCommonOptions(t, &common);

  // eval and features read the same inputs.
  const auto add_inputs = [&](CLI::App* sub, EvalCli* c) {
    sub->add_option("--data", c->data, "Dataset .h5, joints .npy (with --labels) or .npz")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("--split", c->split, "Of a dataset: xsub | xset | NAME[:test|:train], or all")
        ->capture_default_str()
        ->each([c](const std::string&) { c->split_given = true; });
    sub->add_option("--labels", c->labels, "Labels (N,) .npy of a joints .npy (classifier's classes)")
        ->check(CLI::ExistingFile);
    sub->add_option("--lengths", c->lengths, "Frame counts (N,) .npy of a joints .npy")
        ->check(CLI::ExistingFile);
    sub->add_option("--model,--classifier", c->model,
                    "Classifier NAME.pt (with NAME.json); --classifier as in `metrics score`")
        ->required();
    AddCanonicalOptions(sub, &c->canonical);
    sub->add_flag("--json", c->json, "Print one JSON object");
    AddCommonOptions(sub, &common);
  };
  EvalCli eval;
  CLI::App* e = app.add_subcommand("eval", "Top-1, top-5, per-class accuracy and confusion on a split");
  add_inputs(e, &eval);
  e->add_option("--out", eval.out, "Folder for confusion.csv, per_class.csv, per_class.png");

  EvalCli feats;
  CLI::App* f = app.add_subcommand("features", "Eval-mode features (and logits) of a split as .npy");
  add_inputs(f, &feats);
  f->add_option("--out", feats.features, "Features .npy, (N, C) float32")->required();
  f->add_option("--logits", feats.logits, "Logits .npy, (N, classes) float32");

  ImportCli imp;
  CLI::App* i = app.add_subcommand("import", "A PyTorch CTR-GCN or action2motion GRU state_dict -> a dsag classifier");
  i->add_option("--pytorch", imp.pytorch, "torch.save(model.state_dict()) file")->required();
  i->add_option("--topology", imp.topology, "Skeleton the weights were trained on")->required();
  i->add_option("--classes-from", imp.classes_from, "Dataset .h5 whose class table names the outputs")->required();
  i->add_option("--arch", imp.arch, "ctrgcn | ctrgcn-lite | a2m-gru (its layers, widths and actors are read off the weights)")->capture_default_str();
  i->add_option("--window", imp.window, "Frames of the network's input (default: the architecture's: 64, 32, 60)");
  i->add_option("--first-source-id", imp.first_source_id, "Source id of output row 0 (NTU: action 1)")
      ->capture_default_str();
  i->add_option("--key", imp.key, "Key of the state_dict inside a checkpoint dict");
  i->add_flag("--face-front", imp.face_front,
              "The weights read inputs turned to face +x (dsag's default training; not CTR-GCN's)");
  i->add_flag("--hands-from-wrist", imp.hands_from_wrist,
              "The weights read finger joints relative to the wrist (dsag's default training; not CTR-GCN's)");
  i->add_option("--out", imp.out, "Output classifier NAME.pt (+ NAME.json)")->required();
  i->add_flag("--json", imp.json, "Print one JSON object");
  AddCommonOptions(i, &common);

  std::string export_model, export_out;
  bool export_json = false;
  CLI::App* x = app.add_subcommand("export", "A dsag classifier -> a PyTorch state_dict file");
  x->add_option("model", export_model, "Classifier NAME.pt (with NAME.json)")->required();
  x->add_option("--out", export_out, "state_dict file to write")->required();
  x->add_flag("--json", export_json, "Print one JSON object");
  AddCommonOptions(x, &common);

  return RunCommand(app, argc, argv, [&]() -> int {
    Runtime runtime(common);
    if (d->parsed()) return Describe(describe);
    if (t->parsed()) return Train(train);
    if (e->parsed()) return Eval(eval);
    if (f->parsed()) return Features(feats);
    if (i->parsed()) return Import(imp);
    if (x->parsed()) return Export(export_model, export_out, export_json);
    return kExitBadInput;
  });
}

}  // namespace dsag::cli
