#include "classifier/train.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <random>

#include "classifier/distributed.h"
#include "core/error.h"
#include "core/launcher.h"
#include "core/logging.h"
#include "core/version.h"
#include "formats/config.h"
#include "formats/npy.h"

namespace dsag::classifier {
namespace {

double LearningRate(const TrainOptions& o, int epoch0) {
  if (epoch0 < o.warmup_epochs) return o.base_lr * (epoch0 + 1) / o.warmup_epochs;
  int k = 0;
  for (int s : o.lr_steps) k += epoch0 >= s;
  return o.base_lr * std::pow(o.lr_decay, k);
}

// Stratified hold-out: each class's samples shuffled, then classes taken in
// turn (most samples first) until round(n · fraction) are held out; a class
// keeps at least one training sample.
void SplitValidation(const MotionSet& set, double fraction, uint64_t seed,
                     std::vector<int64_t>* train, std::vector<int64_t>* val) {
  std::map<int, std::vector<int64_t>> by_class;
  for (int64_t i = 0; i < set.size(); ++i) by_class[set.label(i)].push_back(i);
  std::mt19937_64 rng(seed ^ 0x5EEDull);
  for (auto& [c, v] : by_class) std::shuffle(v.begin(), v.end(), rng);
  const int64_t want = static_cast<int64_t>(std::llround(set.size() * fraction));
  std::vector<std::vector<int64_t>*> order;
  for (auto& [c, v] : by_class) order.push_back(&v);
  std::stable_sort(order.begin(), order.end(),
                   [](const auto* a, const auto* b) { return a->size() > b->size(); });
  std::vector<size_t> taken(order.size(), 0);
  int64_t held = 0;
  bool progress = true;
  while (held < want && progress) {
    progress = false;
    for (size_t k = 0; k < order.size() && held < want; ++k)
      if (taken[k] + 1 < order[k]->size()) {
        val->push_back((*order[k])[taken[k]++]);
        ++held;
        progress = true;
      }
  }
  for (size_t k = 0; k < order.size(); ++k)
    for (size_t j = taken[k]; j < order[k]->size(); ++j) train->push_back((*order[k])[j]);
  std::sort(train->begin(), train->end());
  std::sort(val->begin(), val->end());
}

double Accuracy(NetworkImpl& model, const MotionSet& set, const std::vector<int64_t>& items,
                const std::vector<int>& class_of_label, const InputTransform& tr, int batch) {
  if (items.empty()) return std::nan("");
  torch::NoGradGuard no_grad;
  model.eval();
  int64_t correct = 0;
  for (size_t s = 0; s < items.size(); s += batch) {
    std::vector<int64_t> chunk(items.begin() + s, items.begin() + std::min(items.size(), s + batch));
    Batch b = MakeBatch(set, chunk, class_of_label, tr, false, 0, 0);
    correct += model.Forward(b.x).logits.argmax(1).eq(b.y).sum().item<int64_t>();
  }
  return static_cast<double>(correct) / items.size();
}

void WriteLogCsv(const std::string& path, const std::vector<EpochLog>& log) {
  std::string text = "epoch,lr,train_loss,train_accuracy,val_accuracy,seconds\n";
  char line[256];
  for (const auto& e : log) {
    std::snprintf(line, sizeof(line), "%d,%.6g,%.6f,%.6f,%.6f,%.3f\n", e.epoch, e.lr, e.train_loss,
                  e.train_accuracy, e.val_accuracy, e.seconds);
    text += line;
  }
  formats::WriteFileAtomic(path, text);
}

nlohmann::ordered_json LogJson(const std::vector<EpochLog>& log) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (const auto& e : log)
    a.push_back({{"epoch", e.epoch}, {"lr", e.lr}, {"train_loss", e.train_loss},
                 {"train_accuracy", e.train_accuracy}, {"val_accuracy", e.val_accuracy},
                 {"seconds", e.seconds}});
  return a;
}

std::vector<EpochLog> LogFromJson(const nlohmann::json& a) {
  std::vector<EpochLog> log;
  for (const auto& r : a) {
    EpochLog e;
    e.epoch = r.at("epoch").get<int>();
    e.lr = r.at("lr").get<double>();
    e.train_loss = r.at("train_loss").get<double>();
    e.train_accuracy = r.at("train_accuracy").get<double>();
    e.val_accuracy = r.at("val_accuracy").is_null() ? std::nan("") : r.at("val_accuracy").get<double>();
    e.seconds = r.at("seconds").get<double>();
    log.push_back(e);
  }
  return log;
}

}  // namespace

void TrainOptions::Bind(formats::ConfigBinder* b) {
  b->Bind("arch", &arch, "ctrgcn | ctrgcn-lite | a2m-gru");
  b->Bind("epochs", &epochs, "training epochs (0: write the initialised network)");
  b->Bind("batch_size", &batch_size, "samples per SGD step");
  b->Bind("base_lr", &base_lr, "learning rate after warm-up");
  b->Bind("momentum", &momentum, "SGD momentum");
  b->Bind("nesterov", &nesterov, "Nesterov momentum");
  b->Bind("weight_decay", &weight_decay, "L2 weight decay");
  b->Bind("warmup_epochs", &warmup_epochs, "linear warm-up epochs");
  b->Bind("lr_steps", &lr_steps, "epochs after which lr is multiplied by lr_decay");
  b->Bind("lr_decay", &lr_decay, "factor at each lr step");
  b->Bind("val_fraction", &val_fraction, "training samples held out to pick the best epoch");
  b->Bind("window", &window, "frames of the network's input (0: the architecture's)");
  b->Bind("channels", &channels, "channels per unit (empty: the architecture's)");
  b->Bind("strides", &strides, "temporal stride per unit (empty: the architecture's)");
  b->Bind("rotation", &rotation, "training rotation range, radians about each axis");
  b->Bind("crop_min", &crop_min, "smallest training crop, as a fraction of the frames");
  b->Bind("face_front", &face_front, "turn each sequence about the up axis so actor 1 faces one way");
  b->Bind("hands_from_wrist", &hands_from_wrist, "joints below a wrist relative to it (fingers at their own scale)");
  b->Bind("dropout", &dropout, "dropout before the final layer");
  b->Bind("seed", &seed, "seed of initialisation, order and augmentation");
}

std::string TrainOptions::Check() const {
  const std::vector<std::string> archs = ArchNames();
  if (std::find(archs.begin(), archs.end(), arch) == archs.end())
    return "arch must be ctrgcn, ctrgcn-lite or a2m-gru";
  if (epochs < 0 || epochs > 100000) return "epochs must be in 0..100000";
  if (batch_size < 2 || batch_size > 65536) return "batch_size must be in 2..65536 (batch norm needs 2)";
  if (!(base_lr > 0 && std::isfinite(base_lr))) return "base_lr must be positive";
  if (!(momentum >= 0 && momentum < 1)) return "momentum must be in [0, 1)";
  if (!(weight_decay >= 0)) return "weight_decay must be >= 0";
  if (warmup_epochs < 0) return "warmup_epochs must be >= 0";
  if (!(lr_decay > 0 && lr_decay <= 1)) return "lr_decay must be in (0, 1]";
  if (!(val_fraction >= 0 && val_fraction < 1)) return "val_fraction must be in [0, 1)";
  if (window != 0 && (window < 8 || window > 4096)) return "window must be 0 or in 8..4096";
  if (!(dropout >= 0 && dropout < 1)) return "dropout must be in [0, 1)";
  if (!(rotation >= 0 && rotation <= 3.14159)) return "rotation must be in [0, pi]";
  if (!(crop_min > 0 && crop_min <= 1)) return "crop_min must be in (0, 1]";
  if (seed < 0) return "seed must be >= 0";
  return "";
}

TrainSummary TrainClassifier(const MotionSet& set, const TrainOptions& o, const std::string& out,
                             bool resume, const std::string& config_yaml,
                             const std::function<void(const EpochLog&)>& on_epoch,
                             const std::shared_ptr<ProcessGroup>& group_in) {
  if (const std::string why = o.Check(); !why.empty()) throw core::UsageError("classifier config: " + why);
  TrainSummary summary;

  // Classes with a training sample make the output layer.
  std::vector<int64_t> count(set.class_names().size(), 0);
  for (int64_t i = 0; i < set.size(); ++i) ++count[set.label(i)];
  ClassifierInfo info;
  info.spec = SpecFromName(o.arch);
  if (o.window > 0) info.spec.window = o.window;
  if (!o.channels.empty()) info.spec.channels = o.channels;
  if (!o.strides.empty()) info.spec.strides = o.strides;
  if (const std::string why = info.spec.Check(); !why.empty())
    throw core::UsageError("classifier config: " + why);
  info.spec.dropout = o.dropout;
  info.skeleton = set.skeleton();
  info.transform = TransformForArch(info.spec, info.skeleton);
  info.transform.rotation = o.rotation;
  info.transform.crop_min = o.crop_min;
  info.transform.face_front = o.face_front;
  info.transform.hands_from_wrist = o.hands_from_wrist;
  // Both are on by default: a skeleton without the joints they need trains
  // without them, said here and recorded in the sidecar.
  if (info.transform.face_front && !info.transform.CanFaceFront()) {
    spdlog::warn("classifier: {} lacks a hip or shoulder joint; training without face_front", info.skeleton.Id());
    info.transform.face_front = false;
  }
  if (info.transform.hands_from_wrist && !info.transform.CanHandsFromWrist()) {
    spdlog::warn("classifier: {} has no joints below a wrist; training without hands_from_wrist", info.skeleton.Id());
    info.transform.hands_from_wrist = false;
  }
  std::vector<int> class_of_label(count.size(), -1);
  for (size_t c = 0; c < count.size(); ++c) {
    if (count[c] == 0) {
      summary.dropped_classes.push_back(set.class_names()[c]);
      continue;
    }
    class_of_label[c] = static_cast<int>(info.class_names.size());
    info.class_names.push_back(set.class_names()[c]);
    info.class_source_ids.push_back(set.class_source_ids()[c]);
  }
  if (info.class_names.size() < 2)
    throw core::InputError(set.path(), "/sequences/label",
                           "the training split holds " + std::to_string(info.class_names.size()) +
                               " class(es); a classifier needs at least 2");
  if (!summary.dropped_classes.empty())
    spdlog::warn("{} of {} classes have no training sample and are left out of the output layer",
                 summary.dropped_classes.size(), count.size());

  std::vector<int64_t> train_items, val_items;
  SplitValidation(set, o.val_fraction, static_cast<uint64_t>(o.seed), &train_items, &val_items);
  summary.train_samples = static_cast<int64_t>(train_items.size());
  summary.val_samples = static_cast<int64_t>(val_items.size());
  info.dataset_checksum = set.ContentChecksum();
  info.dsag_version = core::Version();
  info.training = {{"data", set.path()},
                   {"samples", set.size()},
                   {"train_samples", summary.train_samples},
                   {"val_samples", summary.val_samples},
                   {"dropped_classes", summary.dropped_classes},
                   {"config", config_yaml}};

  const std::shared_ptr<ProcessGroup> group = group_in ? group_in : ProcessGroup::Join(core::LaunchInfo());
  const int world = group->world_size(), rank = group->rank();
  const bool main_rank = group->is_main();
  torch::manual_seed(static_cast<uint64_t>(o.seed));
  Network model = MakeNetwork(info);
  torch::optim::SGD optimizer(model->parameters(), torch::optim::SGDOptions(o.base_lr)
                                                       .momentum(o.momentum)
                                                       .nesterov(o.nesterov)
                                                       .weight_decay(o.weight_decay));
  const std::string stem = RunStem(out);
  const std::string last_path = stem + ".last.pt", optim_path = stem + ".last.optim.pt";
  int start_epoch = 0;
  if (resume) {
    if (!std::filesystem::exists(last_path))
      throw core::InputError(last_path, "", "--resume: no checkpoint of an earlier run here");
    LoadedClassifier last = LoadClassifier(last_path);
    // The same data and config, except that a resumed run may go on for
    // more epochs than the interrupted one planned.
    if (last.info.dataset_checksum != info.dataset_checksum ||
        formats::YamlWithoutKey(last.info.training.value("config", std::string()), "epochs") !=
            formats::YamlWithoutKey(config_yaml, "epochs"))
      throw core::InputError(SidecarPath(last_path), "training",
                             "--resume: the checkpoint was trained on other data or another config");
    ImportState(*model, ExportState(*last.model), last_path);
    torch::load(optimizer, optim_path);
    summary.log = LogFromJson(last.info.results.at("log"));
    summary.best_epoch = last.info.results.value("best_epoch", 0);
    summary.best_val_accuracy = last.info.results.value("best_val_accuracy", 0.0);
    start_epoch = static_cast<int>(summary.log.size());
    if (start_epoch > o.epochs)
      throw core::UsageError("--resume: the checkpoint has " + std::to_string(start_epoch) +
                             " epochs, more than --epochs " + std::to_string(o.epochs));
    spdlog::info("resuming after epoch {}", start_epoch);
  }
  if (world > 1) {
    // Every rank starts from rank 0's weights, whatever it read.
    std::vector<torch::Tensor> state;
    for (auto& p : model->parameters()) state.push_back(p.data());
    for (auto& b : model->buffers()) state.push_back(b);
    group->Broadcast(state);
    info.training["ranks"] = world;
    info.training["launcher"] = group->info().launcher;
  }

  const auto save = [&](const std::string& path, bool with_optimizer) {
    ClassifierInfo i = info;
    i.results = {{"epochs_done", static_cast<int>(summary.log.size())},
                 {"best_epoch", summary.best_epoch},
                 {"best_val_accuracy", summary.best_val_accuracy},
                 {"log", LogJson(summary.log)}};
    SaveClassifier(path, *model, i);
    if (with_optimizer) {
      SaveOptimizerAtomic(optimizer, optim_path);
    }
  };
  if (o.epochs == 0) {
    model->eval();
    if (main_rank) save(out, false);
    group->Barrier();
    return summary;
  }

  // Each rank's shard holds the same count (core::ShardOfRank), so every
  // rank runs the same steps.
  const int64_t per_rank = (static_cast<int64_t>(train_items.size()) + world - 1) / world;
  const int64_t batches_per_epoch = std::max<int64_t>(1, per_rank / o.batch_size);
  core::ProgressBarOptions bar_options;
  bar_options.label = world > 1 ? fmt::format("train (rank 0 of {})", world) : "train";
  bar_options.total = batches_per_epoch * (o.epochs - start_epoch);
  if (!main_rank) bar_options.mode = core::ProgressBarOptions::Mode::kOff;
  core::ProgressBar bar(bar_options);
  for (int epoch = start_epoch; epoch < o.epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    torch::manual_seed(static_cast<uint64_t>(o.seed) * 1000003ull + epoch + 1 +
                       static_cast<uint64_t>(rank) * 0x9E3779B97F4A7C15ull);  // rank 0: a one-process run's
    const double lr = LearningRate(o, epoch);
    for (auto& group : optimizer.param_groups())
      static_cast<torch::optim::SGDOptions&>(group.options()).lr(lr);
    std::vector<int64_t> order = train_items;
    std::mt19937_64 rng(SampleKey(static_cast<uint64_t>(o.seed), epoch, -1));
    std::shuffle(order.begin(), order.end(), rng);
    if (world > 1) order = core::ShardOfRank(order, rank, world);
    model->train();
    double loss_sum = 0;
    int64_t correct = 0, seen = 0;
    for (int64_t b = 0; b < batches_per_epoch; ++b) {
      const size_t lo = static_cast<size_t>(b * o.batch_size);
      // drop_last, as CTR-GCN's loader: every step sees batch_size samples.
      const size_t hi = std::min(order.size(), lo + static_cast<size_t>(o.batch_size));
      std::vector<int64_t> items(order.begin() + lo, order.begin() + hi);
      Batch batch = MakeBatch(set, items, class_of_label, info.transform, true,
                              static_cast<uint64_t>(o.seed), epoch);
      optimizer.zero_grad();
      const Output y = model->Forward(batch.x);
      torch::Tensor loss = torch::nn::functional::cross_entropy(y.logits, batch.y);
      loss.backward();
      group->AverageGradients(model->parameters());
      optimizer.step();
      loss_sum += loss.item<double>() * items.size();
      correct += y.logits.argmax(1).eq(batch.y).sum().item<int64_t>();
      seen += static_cast<int64_t>(items.size());
      bar.Increment();
    }
    if (world > 1) {
      // The epoch's training numbers over every rank's rows.
      const std::vector<double> v = group->Sum({loss_sum, static_cast<double>(correct), static_cast<double>(seen)});
      loss_sum = v[0];
      correct = static_cast<int64_t>(v[1]);
      seen = static_cast<int64_t>(v[2]);
    }
    EpochLog e;
    e.epoch = epoch + 1;
    e.lr = lr;
    e.train_loss = loss_sum / seen;
    e.train_accuracy = static_cast<double>(correct) / seen;
    // Rank 0 validates (its batch-norm statistics are the ones saved).
    e.val_accuracy = main_rank ? Accuracy(*model, set, val_items, class_of_label, info.transform, 32) : 0.0;
    e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    summary.log.push_back(e);
    // Best on validation, the later epoch on ties (a small validation part
    // ties often, and later epochs have seen more steps); without a
    // validation part, the last epoch.
    const bool best = val_items.empty() || summary.best_epoch == 0 ||
                      e.val_accuracy >= summary.best_val_accuracy;
    if (best) {
      summary.best_epoch = e.epoch;
      summary.best_val_accuracy = val_items.empty() ? e.train_accuracy : e.val_accuracy;
      model->eval();
      if (main_rank) save(out, false);
    }
    model->eval();
    if (main_rank) {
      save(last_path, true);
      WriteLogCsv(stem + ".log.csv", summary.log);
    }
    group->Barrier();  // the checkpoint is whole before any rank goes on
    spdlog::info("epoch {}/{}: lr {:.4g} loss {:.4f} train {:.3f} val {:.3f} ({:.1f} s)", e.epoch,
                 o.epochs, e.lr, e.train_loss, e.train_accuracy, e.val_accuracy, e.seconds);
    if (on_epoch) on_epoch(e);
  }
  bar.Finish();
  if (!main_rank) return summary;
  // The best epoch's sidecar carries the whole run's log too.
  LoadedClassifier best = LoadClassifier(out);
  best.info.results["epochs_done"] = static_cast<int>(summary.log.size());
  best.info.results["best_epoch"] = summary.best_epoch;
  best.info.results["best_val_accuracy"] = summary.best_val_accuracy;
  best.info.results["log"] = LogJson(summary.log);
  SaveClassifier(out, *best.model, best.info);
  return summary;
}

std::vector<int> MatchClasses(const ClassifierInfo& info, const MotionSet& set,
                              const std::string& source, bool allow_unknown) {
  if (!set.has_class_table())
    throw core::InputError(set.path(), "labels",
                           "the labels have no class table to match the classifier " + source +
                               "'s classes with (adopt one first)");
  if (set.skeleton().Id() != info.skeleton.Id() ||
      set.skeleton().num_joints() != info.skeleton.num_joints())
    throw core::InputError(set.path(), "/skeleton",
                           "topology " + set.skeleton().Id() + " (" +
                               std::to_string(set.skeleton().num_joints()) +
                               " joints), but the classifier " + source + " was trained on " +
                               info.skeleton.Id() + " (" +
                               std::to_string(info.skeleton.num_joints()) + " joints)");
  std::vector<int> out(set.class_names().size(), -1);
  std::vector<bool> used(set.class_names().size(), false);
  for (int64_t i = 0; i < set.size(); ++i) used[set.label(i)] = true;
  for (size_t c = 0; c < out.size(); ++c) {
    const int id = set.class_source_ids()[c];
    for (size_t k = 0; k < info.class_names.size(); ++k) {
      const bool same = id >= 0 && info.class_source_ids[k] >= 0
                            ? id == info.class_source_ids[k]
                            : set.class_names()[c] == info.class_names[k];
      if (same) out[c] = static_cast<int>(k);
    }
    if (out[c] < 0 && used[c] && !allow_unknown)
      throw core::InputError(set.path(), "/classes",
                             "class '" + set.class_names()[c] + "' (source id " + std::to_string(id) +
                                 ") is not a class of the classifier " + source);
  }
  return out;
}

Inference RunInference(NetworkImpl& model, const InputTransform& tr, const MotionSet& set,
                       const std::vector<int>& class_of_label, int batch_size) {
  torch::NoGradGuard no_grad;
  torch::InferenceMode inference_mode;
  model.eval();
  Inference r;
  r.n = set.size();
  r.classes = model.num_class();
  r.dim = model.feature_dim();
  r.logits.resize(static_cast<size_t>(r.n) * r.classes);
  r.features.resize(static_cast<size_t>(r.n) * r.dim);
  for (int64_t s = 0; s < r.n; s += batch_size) {
    std::vector<int64_t> items;
    for (int64_t i = s; i < std::min(r.n, s + batch_size); ++i) items.push_back(i);
    Batch b = MakeBatch(set, items, class_of_label, tr, false, 0, 0);
    const Output y = model.Forward(b.x);
    const torch::Tensor l = y.logits.contiguous(), f = y.features.contiguous();
    std::copy(l.data_ptr<float>(), l.data_ptr<float>() + l.numel(), r.logits.begin() + s * r.classes);
    std::copy(f.data_ptr<float>(), f.data_ptr<float>() + f.numel(), r.features.begin() + s * r.dim);
  }
  return r;
}

Evaluation Evaluate(const Inference& in, const std::vector<int>& truth) {
  Evaluation e;
  e.n = in.n;
  e.per_class_total.assign(in.classes, 0);
  e.per_class_correct.assign(in.classes, 0);
  e.confusion.assign(static_cast<size_t>(in.classes) * in.classes, 0);
  int64_t top1 = 0, top5 = 0;
  std::vector<int> order(in.classes);
  for (int64_t i = 0; i < in.n; ++i) {
    const float* l = in.logits.data() + i * in.classes;
    std::iota(order.begin(), order.end(), 0);
    const int k = std::min(5, in.classes);
    std::partial_sort(order.begin(), order.begin() + k, order.end(),
                      [&](int a, int b) { return l[a] > l[b] || (l[a] == l[b] && a < b); });
    const int t = truth[i];
    if (t < 0) continue;  // a class the network does not have: wrong
    top1 += order[0] == t;
    top5 += std::find(order.begin(), order.begin() + k, t) != order.begin() + k;
    ++e.per_class_total[t];
    e.per_class_correct[t] += order[0] == t;
    ++e.confusion[static_cast<size_t>(t) * in.classes + order[0]];
  }
  e.top1 = in.n ? static_cast<double>(top1) / in.n : std::nan("");
  e.top5 = in.n ? static_cast<double>(top5) / in.n : std::nan("");
  return e;
}

}  // namespace dsag::classifier
