#include "model/dsag_train.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <numeric>
#include <random>
#include <sstream>

#include <unistd.h>

#include "classifier/checkpoint.h"
#include "classifier/distributed.h"
#include "core/error.h"
#include "core/kinematics.h"
#include "core/launcher.h"
#include "core/logging.h"
#include "core/resample.h"
#include "core/version.h"
#include "formats/config.h"
#include "formats/dataset.h"
#include "formats/motion_set.h"
#include "formats/split.h"
#include "formats/npy.h"
#include "formats/torch_state_dict.h"
#include "model/dsag_data.h"

namespace dsag::model {
namespace {

namespace fs = std::filesystem;

torch::Tensor FloatTensor(const float* data, std::vector<int64_t> shape) {
  return torch::from_blob(const_cast<float*>(data), shape, torch::kFloat32).clone();
}

// Gathers rows `items` of a sample-major array with `row` floats per sample.
torch::Tensor Gather(const std::vector<float>& a, size_t row, const std::vector<int64_t>& items,
                     std::vector<int64_t> shape) {
  torch::Tensor t = torch::empty(shape, torch::kFloat32);
  float* out = t.data_ptr<float>();
  for (size_t k = 0; k < items.size(); ++k)
    std::memcpy(out + k * row, a.data() + items[k] * row, row * sizeof(float));
  return t;
}

}  // namespace

TrainingBatch MakeTrainingBatch(const DsagData& d, const std::vector<int64_t>& items, int classes,
                                const std::vector<int>& parents) {
  const int64_t B = static_cast<int64_t>(items.size()), T = d.frames, P = d.actors, J = d.joints;
  const int64_t Jb = static_cast<int64_t>(d.layout.body.size()), Jh = static_cast<int64_t>(d.layout.hand.size());
  TrainingBatch b;
  b.in.body = Gather(d.body, T * P * Jb * 6, items, {B, T, P * Jb * 6});
  if (Jh > 0) b.in.hand = Gather(d.hand, T * P * Jh * 6, items, {B, T, P * Jh * 6});
  b.in.root = Gather(d.root, T * 3 * P, items, {B, T, 3 * P});
  b.in.wrist = Gather(d.wrist, T * P * 6, items, {B, T, P * 6});
  b.in.duration = Gather(d.duration, T, items, {B, T, 1});
  b.in.viewpoint = Gather(d.viewpoint, 6, items, {B, 6});
  b.in.label = torch::zeros({B, classes});
  b.target.mask = torch::zeros({B, T});
  b.target.leg = torch::zeros({B});
  for (int64_t k = 0; k < B; ++k) {
    b.in.label[k][d.label[items[k]]] = 1.0f;
    b.target.mask[k].narrow(0, 0, d.length[items[k]]).fill_(1.0f);
    b.target.leg[k] = static_cast<float>(d.leg[items[k]]);
  }
  b.target.offsets = Gather(d.offsets, P * J * 3, items, {B, P, J, 3});
  torch::NoGradGuard no_grad;
  const torch::Tensor full = StreamsToSkeleton(b.in.body.reshape({B, T, P, Jb, 6}),
                                               Jh > 0 ? b.in.hand.reshape({B, T, P, Jh, 6}) : torch::Tensor(),
                                               d.layout.body, d.layout.hand);
  b.target.joints = JointsFromRotations(full, b.target.offsets, parents);
  return b;
}

double EpochRow::Term(const std::string& name) const {
  for (const auto& [k, v] : terms)
    if (k == name) return v;
  return std::numeric_limits<double>::quiet_NaN();
}

namespace {

nlohmann::ordered_json LogJson(const std::vector<EpochRow>& log) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (const auto& e : log) {
    nlohmann::ordered_json terms = nlohmann::ordered_json::object();
    for (const auto& [k, v] : e.terms) terms[k] = v;
    a.push_back({{"epoch", e.epoch}, {"lr", e.lr}, {"loss", e.loss}, {"terms", terms}});
    if (std::isfinite(e.static_3d)) a.back()["static_3d"] = e.static_3d;
    a.back()["seconds"] = e.seconds;
    a.back()["samples_per_second"] = e.samples_per_second;
  }
  return a;
}

std::vector<EpochRow> LogFromJson(const nlohmann::ordered_json& a) {
  std::vector<EpochRow> log;
  for (const auto& r : a) {
    EpochRow e;
    e.epoch = r.at("epoch").get<int>();
    e.lr = r.at("lr").get<double>();
    e.loss = r.at("loss").get<double>();
    for (const auto& [k, v] : r.at("terms").items()) e.terms.emplace_back(k, v.get<double>());
    if (r.contains("static_3d")) e.static_3d = r.at("static_3d").get<double>();
    e.seconds = r.at("seconds").get<double>();
    e.samples_per_second = r.at("samples_per_second").get<double>();
    log.push_back(e);
  }
  return log;
}

void WriteTrainCsv(const std::string& path, const std::vector<EpochRow>& log) {
  std::string text = "epoch,lr,loss";
  if (!log.empty())
    for (const auto& [k, v] : log[0].terms) text += "," + k;
  text += ",static_3d,seconds,samples_per_second\n";
  for (const auto& e : log) {
    text += fmt::format("{},{:.6g},{:.6f}", e.epoch, e.lr, e.loss);
    for (const auto& [k, v] : log[0].terms) text += fmt::format(",{:.6f}", e.Term(k));
    text += fmt::format(",{:.6f}", e.static_3d);
    text += fmt::format(",{:.3f},{:.3f}\n", e.seconds, e.samples_per_second);
  }
  formats::WriteFileAtomic(path, text);
}

DsagConfig ConfigFromYaml(const std::string& yaml, const std::string& source) {
  DsagConfig c;
  formats::ConfigBinder binder;
  c.Bind(&binder);
  binder.LoadString(yaml, source);
  if (const std::string why = c.Check(); !why.empty()) throw core::InputError(source, "config", why);
  return c;
}

// Every key of a config, defaults included: configs written before a key
// existed compare equal to today's with that key at its default.
std::string CanonicalYaml(const DsagConfig& config) {
  DsagConfig c = config;
  formats::ConfigBinder b;
  c.Bind(&b);
  return b.Dump();
}

// The first config key (but epochs) whose value differs between a and b, as
// "key: a-value vs b-value"; "" when none does.
std::string FirstDifferentKey(const DsagConfig& a, const DsagConfig& b) {
  std::istringstream x(formats::YamlWithoutKey(CanonicalYaml(a), "epochs")),
      y(formats::YamlWithoutKey(CanonicalYaml(b), "epochs"));
  const auto value = [](const std::string& line) {
    const size_t hash = line.find("  #");
    return line.substr(0, hash == std::string::npos ? line.size() : hash);
  };
  for (std::string p, q; std::getline(x, p) && std::getline(y, q);)
    if (value(p) != value(q)) {
      const size_t colon = p.find(':');
      return value(p) + " vs" + (colon == std::string::npos ? " " + value(q) : value(q).substr(colon + 1));
    }
  return "";
}

}  // namespace

DsagShape ShapeOf(const GeneratorInfo& info) {
  const StreamLayout l = LayoutFor(info.skeleton, info.config);
  return ShapeFor(info.config, static_cast<int>(l.body.size()), static_cast<int>(l.hand.size()),
                  static_cast<int>(info.class_names.size()));
}

DsagNet MakeGenerator(const GeneratorInfo& info) { return DsagNet(info.config, ShapeOf(info)); }

nlohmann::ordered_json ToJson(const GeneratorInfo& info) {
  nlohmann::ordered_json j;
  j["format"] = "dsag-generator";
  j["format_version"] = 1;
  j["config"] = CanonicalYaml(info.config);
  j["topology"] = info.skeleton.Id();
  j["parents"] = info.skeleton.parents;
  nlohmann::ordered_json classes = nlohmann::ordered_json::array();
  for (size_t c = 0; c < info.class_names.size(); ++c)
    classes.push_back({{"index", c},
                       {"name", info.class_names[c]},
                       {"source_id", info.class_source_ids[c]},
                       {"actors", info.class_actors[c]}});
  j["classes"] = classes;
  j["fps"] = info.fps;
  j["rest_offsets"] = info.rest_offsets;
  j["viewpoints"] = info.viewpoints;
  j["start_roots"] = info.start_roots;
  j["viewpoint_labels"] = info.viewpoint_labels;
  j["training"] = info.training;
  j["results"] = info.results;
  j["dataset_checksum"] = info.dataset_checksum;
  j["dsag_version"] = info.dsag_version;
  return j;
}

GeneratorInfo GeneratorInfoFromJson(const nlohmann::ordered_json& j, const std::string& source) {
  const auto field = [&](const char* key) -> const nlohmann::ordered_json& {
    if (!j.is_object() || !j.contains(key))
      throw core::InputError(source, key, "missing: the sidecar of a generator must name it");
    return j.at(key);
  };
  try {
    if (field("format").get<std::string>() != "dsag-generator")
      throw core::InputError(source, "format", "expected \"dsag-generator\"");
    GeneratorInfo info;
    info.config = ConfigFromYaml(field("config").get<std::string>(), source + " (config)");
    info.skeleton = core::SkeletonFromId(field("topology").get<std::string>());
    if (field("parents").get<std::vector<int>>() != info.skeleton.parents)
      throw core::InputError(source, "parents", "do not match the " + info.skeleton.Id() + " skeleton");
    for (const auto& c : field("classes")) {
      info.class_names.push_back(c.at("name").get<std::string>());
      info.class_source_ids.push_back(c.at("source_id").get<int>());
      info.class_actors.push_back(c.at("actors").get<int>());
      if (info.class_actors.back() < 1 || info.class_actors.back() > info.config.actors)
        throw core::InputError(source, "classes.actors", "must be in 1..config actors");
    }
    if (info.class_names.size() < 1) throw core::InputError(source, "classes", "empty");
    info.fps = field("fps").get<double>();
    if (!(info.fps > 0 && info.fps < 10000)) throw core::InputError(source, "fps", "must be in (0, 10000)");
    info.rest_offsets = field("rest_offsets").get<std::vector<float>>();
    const size_t want = static_cast<size_t>(info.config.actors) * info.skeleton.num_joints() * 3;
    if (info.rest_offsets.size() != want)
      throw core::InputError(source, "rest_offsets", "expected " + std::to_string(want) + " values");
    info.viewpoints = field("viewpoints").get<std::vector<float>>();
    info.viewpoint_labels = field("viewpoint_labels").get<std::vector<int>>();
    if (info.viewpoints.size() != info.viewpoint_labels.size() * 6)
      throw core::InputError(source, "viewpoints", "expected 6 values per viewpoint label");
    info.start_roots = field("start_roots").get<std::vector<float>>();
    if (info.start_roots.size() != info.viewpoint_labels.size() * 3)
      throw core::InputError(source, "start_roots", "expected 3 values per viewpoint label");
    for (float v : info.start_roots)
      if (!std::isfinite(v)) throw core::InputError(source, "start_roots", "holds a NaN or infinity");
    for (int l : info.viewpoint_labels)
      if (l < 0 || l >= static_cast<int>(info.class_names.size()))
        throw core::InputError(source, "viewpoint_labels", "a label outside the class table");
    for (float v : info.rest_offsets)
      if (!std::isfinite(v)) throw core::InputError(source, "rest_offsets", "holds a NaN or infinity");
    for (float v : info.viewpoints)
      if (!std::isfinite(v)) throw core::InputError(source, "viewpoints", "holds a NaN or infinity");
    if (j.contains("training")) info.training = j.at("training");
    if (j.contains("results")) info.results = j.at("results");
    if (j.contains("dataset_checksum")) info.dataset_checksum = j.at("dataset_checksum").get<std::string>();
    if (j.contains("dsag_version")) info.dsag_version = j.at("dsag_version").get<std::string>();
    return info;
  } catch (const nlohmann::json::exception& e) {
    throw core::InputError(source, "", std::string("not a generator sidecar: ") + e.what());
  } catch (const core::UsageError& e) {
    throw core::InputError(source, "topology", e.what());
  }
}

void SaveGenerator(const std::string& path, DsagNetImpl& net, const GeneratorInfo& info) {
  const std::vector<uint8_t> bytes = formats::SerializeTorchStateDict(classifier::ExportState(net));
  formats::WriteFileAtomic(path, bytes.data(), bytes.size());
  formats::WriteFileAtomic(classifier::SidecarPath(path), ToJson(info).dump(2) + "\n");
}

LoadedGenerator LoadGenerator(const std::string& path) {
  const std::string sidecar = classifier::SidecarPath(path);
  std::ifstream in(sidecar);
  if (!in)
    throw core::InputError(sidecar, "",
                           "cannot open the sidecar of " + path +
                               " (a generator checkpoint is its weights and this JSON file beside them)");
  // Ordered: the training log's loss terms keep the order they were written in,
  // so a resumed run's train.csv columns are those of its first epochs.
  nlohmann::ordered_json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw core::InputError(sidecar, "", std::string("not JSON: ") + e.what());
  }
  LoadedGenerator g;
  g.info = GeneratorInfoFromJson(j, sidecar);
  g.net = MakeGenerator(g.info);
  classifier::ImportState(*g.net, formats::ReadTorchStateDict(path), path);
  g.net->eval();
  return g;
}

size_t MemoryBudget(size_t memory_bytes) {
  // A budget above the machine's memory would end in the kernel's OOM
  // killer, not in an error.
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return memory_bytes;
  return std::min(memory_bytes, static_cast<size_t>(pages) / 2 * static_cast<size_t>(page));
}

namespace {

// Reads the training part once: every sequence's facts, and its motion
// when it fits r.memory_bytes.
DsagData ScanTrainingPart(const TrainRequest& r) {
  const DsagConfig& c = r.config;
  if (!core::IsTopologicallyOrdered(r.skeleton))
    throw core::InputError(r.data_path, "/skeleton",
                           "topology " + r.skeleton.Id() + " is not in parent-first order; the generator's FK needs it");
  if (r.source.count < 2 || !r.source.read)
    throw core::InputError(r.data_path, "/sequences",
                           "the training part holds " + std::to_string(r.source.count) +
                               " sequence(s); the generator needs at least 2");
  const double need = static_cast<double>(DsagMotionBytes(r.skeleton, c)) * static_cast<double>(r.source.count);
  const double budget = static_cast<double>(MemoryBudget(r.memory_bytes));
  if (budget < static_cast<double>(r.memory_bytes) && need > budget)
    spdlog::warn("the memory budget ({:.1f} GiB) exceeds half of this machine's memory; the training part's "
                 "motion is held only up to {:.1f} GiB",
                 static_cast<double>(r.memory_bytes) / (1 << 30), budget / (1 << 30));
  const bool resident = need <= budget;
  if (!resident)
    spdlog::info("the training part's motion ({:.1f} GiB) exceeds the memory budget ({:.1f} GiB): "
                 "it is read from {} for every batch",
                 need / (1 << 30), budget / (1 << 30), r.data_path);
  return ScanDsagData(r.source, r.skeleton, r.class_source_ids, c, r.data_path, resident);
}

// An epoch's batches, in order: rows of the resident data, or the batch's
// sequences read from the source again and converted one batch ahead on
// a second thread (the batches are the same either way).
class EpochBatches {
 public:
  EpochBatches(const TrainRequest& r, const DsagData& data, std::vector<std::vector<int64_t>> batches)
      : r_(r), data_(data), batches_(std::move(batches)) {
    if (!data_.has_motion() && !batches_.empty()) pending_ = Read(batches_[0]);
  }
  size_t size() const { return batches_.size(); }
  // Batch k's items (indices into the training part).
  const std::vector<int64_t>& items(size_t k) const { return batches_[k]; }
  // Batch k (called for k = 0, 1, ... in order).
  TrainingBatch Get(size_t k) {
    const int C = static_cast<int>(r_.class_names.size());
    if (data_.has_motion()) return MakeTrainingBatch(data_, batches_[k], C, r_.skeleton.parents);
    const DsagData rows = pending_.get();
    if (k + 1 < batches_.size()) pending_ = Read(batches_[k + 1]);
    std::vector<int64_t> local(batches_[k].size());
    std::iota(local.begin(), local.end(), 0);
    return MakeTrainingBatch(rows, local, C, r_.skeleton.parents);
  }

 private:
  std::future<DsagData> Read(const std::vector<int64_t>& items) const {
    return std::async(std::launch::async, [this, items] {
      std::vector<core::Sequence> q;
      q.reserve(items.size());
      for (int64_t i : items) q.push_back(r_.source.read(i));
      return MakeDsagData(q, r_.skeleton, r_.class_source_ids, r_.config, r_.data_path);
    });
  }
  const TrainRequest& r_;
  const DsagData& data_;
  std::vector<std::vector<int64_t>> batches_;
  std::future<DsagData> pending_;
};

// Each training sequence's static-pose error (StaticPoseError3d), from the
// first batch that holds it (the data do not change between epochs).
class StaticPoseReference {
 public:
  StaticPoseReference(int64_t n, const std::vector<int>& parents, const StreamLayout& layout)
      : sum_(static_cast<size_t>(n)), count_(static_cast<size_t>(n)), known_(static_cast<size_t>(n)),
        parents_(parents), layout_(layout) {}

  // The batch's error pooled over its rows, as ComputeLoss's "3d" term.
  double BatchError(const std::vector<int64_t>& items, const TrainingBatch& batch) {
    bool missing = false;
    for (int64_t i : items) missing = missing || !known_[static_cast<size_t>(i)];
    if (missing) {
      const torch::Tensor e = StaticPoseError3d(batch.in, batch.target, parents_, layout_.body, layout_.hand);
      const auto a = e.accessor<double, 2>();
      for (size_t q = 0; q < items.size(); ++q) {
        const auto i = static_cast<size_t>(items[q]);
        sum_[i] = a[static_cast<int64_t>(q)][0];
        count_[i] = a[static_cast<int64_t>(q)][1];
        known_[i] = 1;
      }
    }
    double sum = 0, count = 0;
    for (int64_t i : items) {
      sum += sum_[static_cast<size_t>(i)];
      count += count_[static_cast<size_t>(i)];
    }
    return count > 0 ? sum / count : 0.0;
  }

 private:
  std::vector<double> sum_, count_;
  std::vector<uint8_t> known_;
  const std::vector<int>& parents_;
  const StreamLayout& layout_;
};

TrainResult TrainOne(const TrainRequest& r, const DsagData& data,
                     const std::function<void(const EpochRow&)>& on_epoch) {
  const DsagConfig& c = r.config;
  const int C = static_cast<int>(r.class_names.size());
  const int P = c.actors, J = r.skeleton.num_joints();

  GeneratorInfo info;
  info.config = c;
  info.skeleton = r.skeleton;
  info.class_names = r.class_names;
  info.class_source_ids = r.class_source_ids;
  info.class_actors.assign(C, 1);
  info.fps = r.fps;
  info.rest_offsets.assign(static_cast<size_t>(P) * J * 3, 0.f);
  std::vector<std::vector<int64_t>> by_class(C);
  for (int64_t i = 0; i < data.n; ++i) {
    by_class[data.label[i]].push_back(i);
    info.class_actors[data.label[i]] =
        std::max(info.class_actors[data.label[i]], std::min(P, data.num_actors[i]));
    for (size_t k = 0; k < info.rest_offsets.size(); ++k)
      info.rest_offsets[k] += data.offsets[i * info.rest_offsets.size() + k] / static_cast<float>(data.n);
  }
  // Up to 64 training viewpoints per class, evenly spread over its sequences.
  for (int cl = 0; cl < C; ++cl) {
    const auto& v = by_class[cl];
    const size_t take = std::min<size_t>(64, v.size());
    for (size_t k = 0; k < take; ++k) {
      const int64_t i = v[k * v.size() / take];
      info.viewpoints.insert(info.viewpoints.end(), data.viewpoint.begin() + i * 6,
                             data.viewpoint.begin() + i * 6 + 6);
      info.start_roots.insert(info.start_roots.end(), data.start_root.begin() + i * 3,
                              data.start_root.begin() + i * 3 + 3);
      info.viewpoint_labels.push_back(cl);
    }
  }
  info.dataset_checksum = r.dataset_checksum;
  info.dsag_version = core::Version();
  info.training = {{"data", r.data_path}, {"split", r.split}, {"samples", data.n}};

  torch::manual_seed(static_cast<uint64_t>(c.seed));
  DsagNet net = MakeGenerator(info);
  if (!r.init_from.empty())
    classifier::ImportState(*net, formats::ReadTorchStateDict(r.init_from), r.init_from);
  const std::shared_ptr<ProcessGroup> group =
      r.group ? r.group : ProcessGroup::Join(core::LaunchInfo());  // world 1
  const bool main_rank = group->is_main();
  torch::optim::Adam optimizer(net->parameters(),
                               torch::optim::AdamOptions(c.learning_rate).weight_decay(c.weight_decay));
  const fs::path dir(r.out_dir);
  const std::string last = (dir / "last.pt").string(), optim = (dir / "last.optim.pt").string();
  TrainResult result;
  result.samples = data.n;
  result.parameters = net->NumParameters();
  int start = 0;
  if (r.resume) {
    if (!fs::exists(last) || !fs::exists(optim))
      throw core::InputError(last, "", "--resume: no checkpoint of an earlier run in " + r.out_dir);
    LoadedGenerator prev = LoadGenerator(last);
    if (prev.info.dataset_checksum != info.dataset_checksum)
      throw core::InputError(classifier::SidecarPath(last), "dataset_checksum",
                             "--resume: the checkpoint was trained on other data");
    if (const std::string key = FirstDifferentKey(prev.info.config, c); !key.empty())
      throw core::InputError(classifier::SidecarPath(last), "config",
                             "--resume: the checkpoint was trained with another config (" + key +
                                 " differs; --set it to the checkpoint's value to continue)");
    classifier::ImportState(*net, classifier::ExportState(*prev.net), last);
    torch::load(optimizer, optim);
    result.log = LogFromJson(prev.info.results.at("log"));
    start = static_cast<int>(result.log.size());
    if (start > c.epochs)
      throw core::UsageError("--resume: the checkpoint has " + std::to_string(start) +
                             " epochs, more than epochs " + std::to_string(c.epochs));
    spdlog::info("resuming after epoch {}", start);
  }
  if (group->world_size() > 1) {
    // Every rank starts from rank 0's weights, whatever it read.
    std::vector<torch::Tensor> state;
    for (auto& p : net->parameters()) state.push_back(p.data());
    for (auto& b : net->buffers()) state.push_back(b);
    group->Broadcast(state);
    info.training["ranks"] = group->world_size();
    info.training["launcher"] = group->info().launcher;
  }
  const auto save = [&] {
    if (main_rank) {
      info.results = {{"epochs_done", static_cast<int>(result.log.size())}, {"log", LogJson(result.log)}};
      net->eval();
      SaveGenerator(last, *net, info);
      classifier::SaveOptimizerAtomic(optimizer, optim);
      WriteTrainCsv((dir / "train.csv").string(), result.log);
    }
    group->Barrier();  // the checkpoint is whole before any rank goes on
  };
  const int stop = r.stop_after > 0 ? std::min(r.stop_after, c.epochs) : c.epochs;
  if (c.epochs == 0 || start >= stop) {
    if (start == 0) save();
    return result;
  }

  const int64_t B = c.batch_size;
  const int world = group->world_size(), rank = group->rank();
  const int64_t per_rank = (data.n + world - 1) / world;  // core::ShardOfRank's count
  const int64_t batches = (per_rank + B - 1) / B;
  core::ProgressBarOptions bar_options;
  bar_options.label = world > 1 ? fmt::format("train (rank 0 of {})", world) : "train";
  bar_options.total = batches * (stop - start);
  if (!main_rank) bar_options.mode = core::ProgressBarOptions::Mode::kOff;
  core::ProgressBar bar(bar_options);
  StaticPoseReference still(data.n, r.skeleton.parents, data.layout);
  for (int epoch = start; epoch < stop; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    // Each rank draws its own posterior noise (rank 0: a one-process run's).
    torch::manual_seed(static_cast<uint64_t>(c.seed) * 1000003ull + epoch + 1 +
                       static_cast<uint64_t>(rank) * 0x9E3779B97F4A7C15ull);
    const double lr = LearningRateAt(c, epoch);
    for (auto& group : optimizer.param_groups())
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    std::vector<int64_t> order(data.n);
    std::iota(order.begin(), order.end(), 0);
    std::mt19937_64 rng(static_cast<uint64_t>(c.seed) * 0x9E3779B97F4A7C15ull + epoch);
    std::shuffle(order.begin(), order.end(), rng);
    if (world > 1) order = core::ShardOfRank(order, rank, world);
    net->train();
    std::vector<std::pair<std::string, double>> sums;
    double loss_sum = 0, static_weighted = 0;
    int64_t seen = 0;
    std::vector<std::vector<int64_t>> batch_items;
    for (int64_t k = 0; k < batches; ++k) {
      const int64_t lo = k * B, hi = std::min<int64_t>(static_cast<int64_t>(order.size()), lo + B);
      if (hi - lo < 2) break;  // batch norm needs two samples
      batch_items.emplace_back(order.begin() + lo, order.begin() + hi);
    }
    EpochBatches epoch_batches(r, data, std::move(batch_items));
    for (size_t k = 0; k < epoch_batches.size(); ++k) {
      const std::vector<int64_t>& items = epoch_batches.items(k);
      TrainingBatch batch = epoch_batches.Get(k);
      if (const double s = PosteriorNoiseScale(c, epoch); s < 1.0)
        batch.in.noise = torch::randn({static_cast<int64_t>(items.size()), c.latent}) * s;
      optimizer.zero_grad();
      const DsagOutput out = net->Forward(batch.in);
      const DsagLoss loss = ComputeLoss(c, batch.in, out, batch.target, r.skeleton.parents,
                                        data.layout.body, data.layout.hand, data.layout.legs);
      if (c.loss_3d) static_weighted += still.BatchError(items, batch) * static_cast<double>(items.size());
      loss.total.backward();
      // The step's loss rides along with the gradients: every rank sees the
      // mean and stops together on a non-finite one.
      std::vector<double> step_loss = {loss.total.item<double>()};
      group->AverageGradients(net->parameters(), &step_loss);
      optimizer.step();
      const double n = static_cast<double>(items.size());
      const double total = step_loss[0];  // this rank's loss with one rank, else the ranks' mean
      if (!std::isfinite(total))
        throw core::InputError(r.data_path, "training",
                               fmt::format("the loss became {} at epoch {} (lower learning_rate?)", total, epoch + 1));
      loss_sum += total * n;
      if (sums.empty())
        for (const auto& [name, t] : loss.terms) sums.emplace_back(name, 0.0);
      std::string note = fmt::format("loss {:.4f}", total);
      for (size_t q = 0; q < loss.terms.size(); ++q) {
        const double v = loss.terms[q].second.item<double>();
        sums[q].second += v * n;
        note += fmt::format(" {} {:.4f}", loss.terms[q].first, v);
      }
      seen += static_cast<int64_t>(items.size());
      bar.SetNote(note);
      bar.Increment();
    }
    if (world > 1) {
      // The epoch's means over every rank's rows.
      std::vector<double> v = {loss_sum, static_cast<double>(seen), static_weighted};
      for (const auto& [name, x] : sums) v.push_back(x);
      v = group->Sum(v);
      loss_sum = v[0];
      seen = static_cast<int64_t>(v[1]);
      static_weighted = v[2];
      for (size_t q = 0; q < sums.size(); ++q) sums[q].second = v[3 + q];
    }
    EpochRow e;
    e.epoch = epoch + 1;
    e.lr = lr;
    e.loss = loss_sum / static_cast<double>(seen);
    for (auto& [name, v] : sums) e.terms.emplace_back(name, v / static_cast<double>(seen));
    if (c.loss_3d) e.static_3d = static_weighted / static_cast<double>(seen);
    e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    e.samples_per_second = static_cast<double>(seen) / e.seconds;
    result.log.push_back(e);
    save();
    spdlog::debug("epoch {}/{}: lr {:.4g} loss {:.4f} ({:.1f} samples/s)", e.epoch, c.epochs, e.lr,
                  e.loss, e.samples_per_second);
    if (on_epoch) on_epoch(e);
  }
  bar.Finish();
  return result;
}

// The sum of `value` over a restart candidate's last (up to) 10 epochs.
template <typename Value>
double LastEpochsSum(const std::vector<EpochRow>& log, Value value) {
  double sum = 0;
  for (size_t k = log.size() - std::min<size_t>(10, log.size()); k < log.size(); ++k) sum += value(log[k]);
  return sum;
}

// A restart candidate's score: its mean training loss over its last (up to) 10 epochs.
double CandidateScore(const std::vector<EpochRow>& log) {
  const size_t n = std::min<size_t>(10, log.size());
  return n ? LastEpochsSum(log, [](const EpochRow& e) { return e.loss; }) / static_cast<double>(n)
           : std::numeric_limits<double>::infinity();
}

// A restart candidate's "3d" term over the static-pose reference over the
// same epochs (the plateau is well above 1: 2.26-2.28 on the demo corpus);
// NaN without a 3D term.
double CandidateMotionRatio(const std::vector<EpochRow>& log) {
  const double fit = LastEpochsSum(log, [](const EpochRow& e) { return e.Term("3d"); });
  const double still = LastEpochsSum(log, [](const EpochRow& e) { return e.static_3d; });
  return !log.empty() && still > 0 ? fit / still : std::numeric_limits<double>::quiet_NaN();
}

void CopyFileAtomic(const fs::path& from, const fs::path& to) {
  const std::vector<uint8_t> bytes = formats::ReadFileBytes(from.string());
  core::WriteFileAtomic(to.string(), bytes.data(), bytes.size());
}

}  // namespace

void SetTrainingData(const formats::DatasetReader& reader, const formats::SplitSelector& split, TrainRequest* r) {
  std::vector<int64_t> items;
  if (split.name.empty()) {
    items.resize(static_cast<size_t>(reader.num_sequences()));
    std::iota(items.begin(), items.end(), 0);
  } else {
    items = formats::SelectSplit(reader.metadata(), split.name, split.part, reader.path());
  }
  double fps = 0;
  for (int64_t i : items) fps += reader.metadata()[static_cast<size_t>(i)].fps / static_cast<double>(items.size());
  r->skeleton = reader.skeleton();
  r->class_names = reader.class_names();
  r->class_source_ids = reader.class_source_ids();
  r->fps = fps > 0 ? fps : 30.0;
  r->data_path = reader.path();
  r->split = split.name.empty() ? "all" : split.ToString();
  r->dataset_checksum = formats::MotionSet(reader.path(), split).ContentChecksum();
  r->source.count = static_cast<int64_t>(items.size());
  r->source.read = [&reader, items](int64_t k) { return reader.ReadSequence(items[static_cast<size_t>(k)]); };
}

TrainResult TrainGenerator(const TrainRequest& r, const std::function<void(const EpochRow&)>& on_epoch) {
  const DsagConfig& c = r.config;
  if (const std::string why = c.Check(); !why.empty()) throw core::UsageError("generator config: " + why);
  const DsagData data = ScanTrainingPart(r);
  if (c.restarts <= 1) return TrainOne(r, data, on_epoch);
  if (!r.init_from.empty())
    throw core::UsageError("restarts > 1 tries fresh initialisations; it cannot start from --init-from");
  TrainRequest base = r;
  base.group = r.group ? r.group : ProcessGroup::Join(core::LaunchInfo());  // world 1
  const bool main_rank = base.group->is_main();
  const fs::path dir(r.out_dir), restarts = dir / "restarts", chosen_path = restarts / "chosen.json";
  int chosen = -1;
  if (r.resume && fs::exists(chosen_path)) {
    const std::vector<uint8_t> bytes = formats::ReadFileBytes(chosen_path.string());
    try {
      const nlohmann::json j = nlohmann::json::parse(bytes.begin(), bytes.end());
      chosen = j.at("chosen_seed").get<int>();
      if (chosen < c.seed || chosen >= c.seed + c.restarts + c.restart_more)
        throw std::out_of_range("not one of the candidates");
    } catch (const std::exception& e) {
      throw core::InputError(chosen_path.string(), "chosen_seed",
                             std::string("--resume: not a restart record of this config: ") + e.what());
    }
    spdlog::info("resuming the restart with seed {} (chosen earlier, {})", chosen, chosen_path.string());
  } else {
    nlohmann::ordered_json candidates = nlohmann::ordered_json::array();
    double best = std::numeric_limits<double>::infinity(), best_moving = best;
    int chosen_moving = -1;
    // Without a 3D term there is no plateau test, and no further candidates.
    const int most = c.restarts + (c.loss_3d ? c.restart_more : 0);
    for (int k = 0; k < most; ++k) {
      if (k >= c.restarts && chosen_moving >= 0) break;
      if (k == c.restarts)
        spdlog::info("restarts: none of the {} candidates has left the static-pose plateau (3D term below {} x "
                     "that of holding each sequence's mean pose); trying up to {} more",
                     c.restarts, c.restart_escape, c.restart_more);
      TrainRequest cand = base;
      cand.config.seed = c.seed + k;
      cand.out_dir = (restarts / fmt::format("seed_{}", cand.config.seed)).string();
      cand.stop_after = std::min(c.restart_epochs, c.epochs);  // restart_epochs >= epochs: best of full runs
      cand.resume = r.resume && fs::exists(fs::path(cand.out_dir) / "last.pt");
      if (main_rank) fs::create_directories(cand.out_dir);
      spdlog::info("restart {} of {}: seed {}, {} epochs", k + 1, k < c.restarts ? c.restarts : most,
                   cand.config.seed, c.restart_epochs);
      const TrainResult t = TrainOne(cand, data, nullptr);
      const double score = CandidateScore(t.log), ratio = CandidateMotionRatio(t.log);
      const bool moving = ratio < c.restart_escape;  // false for NaN
      candidates.push_back({{"seed", cand.config.seed},
                            {"loss_last_10_epochs", score},
                            {"3d_over_static_last_10_epochs", std::isfinite(ratio) ? nlohmann::ordered_json(ratio)
                                                                                   : nlohmann::ordered_json()},
                            {"left_static_plateau", moving},
                            {"dir", cand.out_dir}});
      spdlog::info("restart seed {}: loss {:.4f}, 3D term {:.3f} x that of holding each sequence's mean pose{}",
                   cand.config.seed, score, ratio, moving ? "" : " (on the static-pose plateau)");
      // Ties and NaN go to the earlier seed.
      if (score < best) {
        best = score;
        chosen = cand.config.seed;
      }
      if (moving && score < best_moving) {
        best_moving = score;
        chosen_moving = cand.config.seed;
      }
    }
    if (chosen_moving >= 0) {
      chosen = chosen_moving;
      best = best_moving;
    } else if (c.loss_3d) {
      spdlog::warn("restarts: no candidate left the static-pose plateau in {} epochs; its samples may barely move "
                   "(more restarts, restart_more or restart_epochs)",
                   c.restart_epochs);
    }
    if (chosen < 0) chosen = c.seed;
    spdlog::info("restarts: seed {} has the lowest training loss ({:.4f}){}; it trains on to epoch {}", chosen, best,
                 chosen_moving >= 0 ? " of those off the plateau" : "", c.epochs);
    if (main_rank) {
      const nlohmann::ordered_json record = {
          {"restart_epochs", c.restart_epochs},
          {"restart_escape", c.restart_escape},
          {"criterion",
           "the lowest mean training loss over the last 10 epochs among the candidates off the static-pose plateau "
           "(3D term below restart_escape times the static mean poses'), of all candidates when none is"},
          {"candidates", candidates},
          {"chosen_seed", chosen}};
      core::WriteFileAtomic(chosen_path.string(), record.dump(2) + "\n");
    }
  }
  const fs::path from = restarts / fmt::format("seed_{}", chosen);
  TrainRequest main = base;
  main.config.seed = chosen;
  main.resume = true;
  if (main_rank && !(r.resume && fs::exists(dir / "last.pt") && fs::exists(dir / "last.optim.pt"))) {
    // The candidate's state continues in RUN: its weights, optimiser, log.
    for (const char* name : {"last.pt", "last.json", "last.optim.pt", "train.csv"})
      CopyFileAtomic(from / name, dir / name);
  }
  base.group->Barrier();
  return TrainOne(main, data, on_epoch);
}

std::vector<core::Sequence> Generate(const LoadedGenerator& g, const GenerateRequest& r) {
  const GeneratorInfo& info = g.info;
  const DsagConfig& c = info.config;
  const StreamLayout layout = LayoutFor(info.skeleton, c);
  const int C = static_cast<int>(info.class_names.size()), T = c.frames, P = c.actors;
  const int J = info.skeleton.num_joints();
  std::vector<std::vector<int>> views(C);
  for (size_t k = 0; k < info.viewpoint_labels.size(); ++k) views[info.viewpoint_labels[k]].push_back(static_cast<int>(k));
  torch::NoGradGuard no_grad;
  torch::manual_seed(r.seed);
  std::mt19937_64 rng(r.seed ^ 0x6A09E667F3BCC909ull);
  DsagNet net = g.net;  // the holder's shared module, non-const
  net->eval();
  std::vector<core::Sequence> out;
  out.reserve(r.labels.size());
  const core::ResampleOptions up = core::ResampleOptions::DsagUpsampling();
  if (!r.frames.empty() && r.frames.size() != r.labels.size())
    throw std::invalid_argument("Generate: frames must be empty or one per label");
  for (int f : r.frames)
    if (f < 1) throw core::UsageError("a requested length below one frame");
  for (size_t lo = 0; lo < r.labels.size(); lo += r.batch_size) {
    const size_t hi = std::min(r.labels.size(), lo + static_cast<size_t>(r.batch_size));
    const int64_t B = static_cast<int64_t>(hi - lo);
    std::vector<int64_t> labels(r.labels.begin() + lo, r.labels.begin() + hi);
    for (int64_t l : labels)
      if (l < 0 || l >= C) throw core::UsageError("a label outside the generator's " + std::to_string(C) + " classes");
    torch::Tensor y = torch::zeros({B, C});
    torch::Tensor vp = torch::zeros({B, 6});
    std::vector<float> start(static_cast<size_t>(B) * 3, 0.f);
    for (int64_t k = 0; k < B; ++k) {
      y[k][labels[k]] = 1.0f;
      const auto& v = views[labels[k]];
      if (v.empty()) {
        const float identity[6] = {1, 0, 0, 1, 0, 0};
        vp[k] = FloatTensor(identity, {6});
      } else {
        const int pick = v[std::uniform_int_distribution<size_t>(0, v.size() - 1)(rng)];
        vp[k] = FloatTensor(info.viewpoints.data() + 6 * pick, {6});
        std::copy(info.start_roots.begin() + 3 * pick, info.start_roots.begin() + 3 * pick + 3, start.begin() + 3 * k);
      }
    }
    const torch::Tensor z = net->SamplePrior(torch::tensor(labels, torch::kInt64));
    const DsagOutput o = net->Decode(z, y, vp);
    const torch::Tensor full = StreamsToSkeleton(o.body, o.hand, layout.body, layout.hand).contiguous();
    const torch::Tensor dur = o.duration.contiguous();
    const torch::Tensor root = o.root.defined() ? o.root.contiguous() : torch::zeros({B, T, 3 * P});
    for (int64_t k = 0; k < B; ++k) {
      const int label = static_cast<int>(labels[k]);
      // Steps decoded, and frames after resampling (length · stride, or the
      // requested length).
      int L = LengthFromCurve(dur[k].data_ptr<float>(), T, c.duration_threshold);
      int64_t frames = static_cast<int64_t>(L) * c.stride;
      if (!r.frames.empty()) {
        const int want = r.frames[lo + k];
        L = std::min(T, (want + c.stride - 1) / c.stride);
        frames = std::min<int64_t>(want, static_cast<int64_t>(T) * c.stride);
      }
      core::Sequence q;
      q.name = fmt::format("gen{:06d}_c{:03d}", lo + k, info.class_source_ids[label] >= 0 ? info.class_source_ids[label] : label);
      q.label = label;
      q.num_frames = L;
      q.fps = info.fps / c.stride;
      const float* rot = full[k].data_ptr<float>();   // T, P, J, 6
      const float* rt = root[k].data_ptr<float>();    // T, 3P
      for (int p = 0; p < info.class_actors[label]; ++p) {
        core::ActorMotion a;
        a.rotations_6d.resize(static_cast<size_t>(L) * J * 6);
        a.root.resize(static_cast<size_t>(L) * 3);
        for (int t = 0; t < L; ++t) {
          std::memcpy(a.rotations_6d.data() + static_cast<size_t>(t) * J * 6,
                      rot + (static_cast<size_t>(t) * P + p) * J * 6, J * 6 * sizeof(float));
          for (int d = 0; d < 3; ++d)
            a.root[3 * t + d] = start[3 * k + d] + rt[t * 3 * P + d] + (p > 0 ? rt[t * 3 * P + 3 * p + d] : 0.f);
        }
        a.rest_offsets.assign(info.rest_offsets.begin() + static_cast<size_t>(p) * J * 3,
                              info.rest_offsets.begin() + static_cast<size_t>(p + 1) * J * 3);
        a.joints.resize(static_cast<size_t>(L) * J * 3);
        a.valid.assign(L, 1);
        q.actors.push_back(std::move(a));
      }
      if (frames != L) q = core::ResampleSequence(q, J, frames, up);
      for (auto& a : q.actors) {
        a.valid.assign(q.num_frames, 1);
        core::ForwardKinematicsSixd(info.skeleton.parents, q.num_frames, a.rotations_6d.data(),
                                    a.rest_offsets.data(), a.root.data(), a.joints.data());
      }
      q.fps = info.fps;
      out.push_back(std::move(q));
    }
  }
  return out;
}

}  // namespace dsag::model
