// Training and sampling the DSAG generator, and its checkpoint on disk.
//
// A run folder RUN holds last.pt (the network's state_dict in PyTorch's
// torch.save format, the reference's names: torch.load reads it and the
// release's Model(...).load_state_dict accepts it), last.json (the sidecar:
// config, skeleton, classes, rest skeleton and viewpoints for sampling, the
// training log), last.optim.pt (Adam's state, for --resume), train.csv.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <limits>
#include <string>
#include <vector>

#include "core/sequence.h"
#include "core/skeleton.h"
#include "model/dsag_config.h"
#include "model/dsag_data.h"
#include "model/dsag_net.h"

namespace dsag::model {

}  // namespace dsag::model
namespace dsag::classifier {
class ProcessGroup;  // classifier/distributed.h
}  // namespace dsag::classifier
namespace dsag::model {

using classifier::ProcessGroup;

struct GeneratorInfo {
  DsagConfig config;
  core::Skeleton skeleton;
  std::vector<std::string> class_names;
  std::vector<int> class_source_ids;
  std::vector<int> class_actors;    // actors of each class's training sequences (1 or 2)
  std::vector<float> rest_offsets;  // P·J·3: the training sequences' mean rest skeleton per slot
  std::vector<float> viewpoints;    // k·6: training viewpoints, sampled per class
  std::vector<float> start_roots;   // k·3: actor 1's first root translation of each
  std::vector<int> viewpoint_labels;
  double fps = 30;                  // the dataset's frame rate (steps are fps / stride)
  nlohmann::ordered_json training = nlohmann::ordered_json::object();
  nlohmann::ordered_json results = nlohmann::ordered_json::object();
  std::string dataset_checksum;
  std::string dsag_version;
};

DsagShape ShapeOf(const GeneratorInfo& info);
nlohmann::ordered_json ToJson(const GeneratorInfo& info);
GeneratorInfo GeneratorInfoFromJson(const nlohmann::ordered_json& j, const std::string& source);

struct LoadedGenerator {
  GeneratorInfo info;
  DsagNet net{nullptr};
};
// Writes weights and sidecar, each atomically.
void SaveGenerator(const std::string& path, DsagNetImpl& net, const GeneratorInfo& info);
// Reads both (InputError naming the file and field for anything unsound);
// the network is in eval mode.
LoadedGenerator LoadGenerator(const std::string& path);

// A fresh network from libtorch's generator (seed it first).
DsagNet MakeGenerator(const GeneratorInfo& info);

// One training batch: sequences `items` of `data` as the network reads them
// (one-hot labels of `classes`), with the targets (root-relative joints by FK
// of the true rotations, rest offsets, step mask, leg flags).
struct TrainingBatch {
  DsagInput in;
  DsagTarget target;
};
TrainingBatch MakeTrainingBatch(const DsagData& data, const std::vector<int64_t>& items, int classes,
                                const std::vector<int>& parents);

struct TrainRequest {
  // The training part, with rotations: read once for every sequence's facts
  // (and its motion, when that fits memory_bytes), then per batch.
  SequenceSource source;
  // Motion rows (DsagMotionBytes each) kept in memory up to this many bytes
  // (and at most half the machine's physical memory).
  // A larger training part is read from the source again for every batch,
  // one batch ahead on a second thread: memory stays that of a few batches.
  // Either way the batches, and so the weights, are the same bit for bit.
  size_t memory_bytes = size_t{2} << 30;
  core::Skeleton skeleton;
  std::vector<std::string> class_names;
  std::vector<int> class_source_ids;
  double fps = 30;
  std::string data_path, split, dataset_checksum;
  DsagConfig config;
  std::string out_dir;
  bool resume = false;
  std::string init_from;  // a state_dict to start from (strict names and shapes)
  // Stop after this many epochs (0: config.epochs); the schedule stays that
  // of config.epochs, so a resume to them equals an uninterrupted run.
  int stop_after = 0;
  // Data-parallel: this process's group (null or world 1: one process). Each
  // rank trains on its shard of every epoch (batch_size rows per rank and
  // step), gradients are averaged over ranks, rank 0 alone writes the run
  // folder; the others read it for --resume.
  std::shared_ptr<ProcessGroup> group;
};

}  // namespace dsag::model
namespace dsag::formats {
class DatasetReader;  // formats/dataset.h
struct SplitSelector;  // formats/split.h
}  // namespace dsag::formats
namespace dsag::model {

// Fills r's data from a dataset file: the training part of `split` (no name:
// every sequence) as a source reading `reader` on demand (the reader must
// outlive the training), the skeleton, classes, mean frame rate, the part's
// content checksum, data path and split name.
void SetTrainingData(const formats::DatasetReader& reader, const formats::SplitSelector& split,
                     TrainRequest* r);

// The bytes of training motion a request with `memory_bytes` may hold: at
// most half the machine's physical memory.
size_t MemoryBudget(size_t memory_bytes);

struct EpochRow {
  int epoch = 0;  // 1-based
  double lr = 0, loss = 0, seconds = 0, samples_per_second = 0;
  std::vector<std::pair<std::string, double>> terms;
  // The "3d" term a motionless prediction would score on the epoch's batches
  // (StaticPoseError3d; NaN without the 3D loss or in logs before it).
  double static_3d = std::numeric_limits<double>::quiet_NaN();
  // The value of loss term `name`; NaN when this epoch has no such term.
  double Term(const std::string& name) const;
};

struct TrainResult {
  std::vector<EpochRow> log;
  int64_t samples = 0;
  int64_t parameters = 0;
};

// Trains and writes RUN/last.{pt,json,optim.pt} and RUN/train.csv after
// every epoch. --resume continues from them and ends with the same weights
// as an uninterrupted run. `on_epoch` runs after each epoch's files.
// With config.restarts > 1, each candidate seed trains in
// RUN/restarts/seed_<s>/ for restart_epochs, RUN/restarts/chosen.json
// records their losses and the choice, and the chosen candidate's files
// continue in RUN (--resume picks up in either phase).
TrainResult TrainGenerator(const TrainRequest& request,
                           const std::function<void(const EpochRow&)>& on_epoch = nullptr);

struct GenerateRequest {
  std::vector<int> labels;  // one entry per sequence to generate (generator class index)
  // Empty: each length from the duration curve. Otherwise one per label, in
  // the dataset's frames: the sequence is decoded over ceil(frames / stride)
  // steps (at most the config's frames) and resampled to that many frames
  // (at most frames · stride), the duration curve unused.
  std::vector<int> frames;
  uint64_t seed = 0;
  int batch_size = 100;
};

// Samples one sequence per label: a latent code from the prior, a training
// sequence's viewpoint and starting root position (the data's frame: the
// trajectory is decoded relative to it), decoding; the length from the
// duration curve or request.frames;
// bicubic resampling from steps back to the dataset's frame rate
// (length · stride frames); FK with the stored rest skeleton. The same seed
// gives the same sequences. Names are "gen<index>_<class source id>".
std::vector<core::Sequence> Generate(const LoadedGenerator& generator, const GenerateRequest& request);

}  // namespace dsag::model
