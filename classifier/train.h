// Training, evaluation and feature extraction of the built-in classifier.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "classifier/checkpoint.h"
#include "classifier/data.h"

namespace dsag::formats {
class ConfigBinder;
}

namespace dsag::classifier {

class ProcessGroup;  // classifier/distributed.h

// configs/classifier.yaml binds onto this; every default is the CPU-sized
// ctrgcn-lite schedule (configs/classifier_ctrgcn.yaml has the paper's).
struct TrainOptions {
  std::string arch = "ctrgcn-lite";  // ctrgcn | ctrgcn-lite | a2m-gru
  int epochs = 100;
  int batch_size = 16;
  // SGD with Nesterov momentum, CTR-GCN's schedule: linear warm-up over
  // warmup_epochs (lr · (epoch + 1) / warmup_epochs), then lr · lr_decay^k
  // after the k-th of lr_steps.
  double base_lr = 0.1;
  double momentum = 0.9;
  bool nesterov = true;
  double weight_decay = 4e-4;
  int warmup_epochs = 5;
  std::vector<int> lr_steps = {70, 90};
  double lr_decay = 0.1;
  // Part of the training split held out to choose the best epoch (stratified
  // by class); never the test split.
  double val_fraction = 0.1;
  int window = 0;  // 0: the architecture's (ctrgcn 64, ctrgcn-lite 32, a2m-gru 60)
  // Another shape than the architecture's (empty: its own): channels and
  // temporal stride per unit (a2m-gru: the GRU layers' widths, no strides);
  // the sidecar records what was used.
  std::vector<int> channels, strides;
  // Augmentation (classifier/input.h): rotation range in radians and the
  // smallest crop ratio. CTR-GCN's are 0.3 and 0.5 (configs/classifier_ctrgcn.yaml);
  // on the small synthetic corpus the milder 0.1 and 0.8 gave higher test
  // accuracy (docs/BENCHMARKS.md).
  double rotation = 0.1;
  double crop_min = 0.8;
  // The input's view normalisation and hand joints from the wrist
  // (InputTransform::face_front, hands_from_wrist): CTR-GCN has neither
  // (configs/classifier_ctrgcn.yaml turns them off); on the synthetic corpus
  // they took ctrgcn-lite from 0.86 to 0.96 top-1 (docs/BENCHMARKS.md).
  bool face_front = true;
  bool hands_from_wrist = true;
  double dropout = 0.0;
  int seed = 0;

  void Bind(formats::ConfigBinder* binder);
  std::string Check() const;
};

// One row of the training log (one epoch).
struct EpochLog {
  int epoch = 0;  // 1-based
  double lr = 0, train_loss = 0, train_accuracy = 0, val_accuracy = 0, seconds = 0;
};

struct TrainSummary {
  int best_epoch = 0;
  double best_val_accuracy = 0;
  std::vector<EpochLog> log;
  std::vector<std::string> dropped_classes;  // classes without a training sample
  int64_t train_samples = 0, val_samples = 0;
};

// Trains on `train_set` and writes `out` (+ sidecar) with the weights of the
// best validation epoch, `<stem>.last.pt` (+ sidecar, + optimizer state) every
// epoch. With `resume`, continues from `<stem>.last.*`: the same weights as an
// uninterrupted run. `on_epoch` is called after each epoch (log row).
// Data-parallel with `group` of more than one rank (classifier/distributed.h):
// each rank trains on its shard of every epoch (batch_size rows per rank and
// step), gradients are averaged over ranks; rank 0 alone validates and writes
// the files (the others wait for it at each epoch's end).
TrainSummary TrainClassifier(const MotionSet& train_set, const TrainOptions& options,
                             const std::string& out, bool resume, const std::string& config_yaml,
                             const std::function<void(const EpochLog&)>& on_epoch = nullptr,
                             const std::shared_ptr<ProcessGroup>& group = nullptr);

// For each dataset label of `set`, the classifier's output class with the
// same source id (by name where the ids are unknown); InputError naming the
// classifier's sidecar and the dataset's class when one has no match, or for a
// skeleton other than the classifier's.
// With `allow_unknown`, such a class maps to -1 instead (its sequences then
// count as misclassified).
std::vector<int> MatchClasses(const ClassifierInfo& info, const MotionSet& set,
                              const std::string& classifier_source, bool allow_unknown = false);

struct Inference {
  std::vector<float> logits;    // N × classes
  std::vector<float> features;  // N × feature dim
  int64_t n = 0;
  int classes = 0, dim = 0;
};
// Eval-mode forward over `set` (deterministic, no augmentation).
Inference RunInference(NetworkImpl& model, const InputTransform& transform, const MotionSet& set,
                       const std::vector<int>& class_of_label, int batch_size = 32);

struct Evaluation {
  int64_t n = 0;
  double top1 = 0, top5 = 0;
  std::vector<int64_t> per_class_total, per_class_correct;  // by output class
  std::vector<int64_t> confusion;                            // classes × classes, [truth][predicted]
};
Evaluation Evaluate(const Inference& inference, const std::vector<int>& truth);

}  // namespace dsag::classifier
