// The classifier networks' common face: every architecture (classifier/
// arch.h) reads the same (N, C = 3, T, V, M) input the transform builds and
// returns logits and the features FID uses, so training, evaluation,
// checkpoints and metrics take any of them.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "classifier/arch.h"

namespace dsag::classifier {

// The output of a forward pass: logits (N, classes) and the features
// (N, spec.FeatureDim()) before the final linear layer.
struct Output {
  torch::Tensor logits;
  torch::Tensor features;
};

class NetworkImpl : public torch::nn::Module {
 public:
  NetworkImpl(const ArchSpec& spec, int num_class, int num_point)
      : spec_(spec), num_class_(num_class), num_point_(num_point) {}
  ~NetworkImpl() override = default;

  // x: (N, C=3, T, V, M) float32.
  virtual Output Forward(const torch::Tensor& x) = 0;
  // Multiply-accumulates of one forward pass on one sample (N = 1, T = window).
  virtual int64_t MacsPerSample() const = 0;

  const ArchSpec& spec() const { return spec_; }
  int num_class() const { return num_class_; }
  int num_point() const { return num_point_; }
  int feature_dim() const { return spec_.FeatureDim(); }
  // Trainable parameters (buffers not counted), as sum(p.numel()) over
  // model.parameters() in the reference.
  int64_t NumParameters() const {
    int64_t total = 0;
    for (const auto& p : parameters()) total += p.numel();
    return total;
  }

 protected:
  ArchSpec spec_;
  int num_class_ = 0;
  int num_point_ = 0;
};

using Network = std::shared_ptr<NetworkImpl>;

// Whether forward passes take each network's fast path (the default; the
// same function to float rounding: in eval mode CTR-GCN reordered and
// batch-norm-folded and a2m-gru's fused GRU; in training a2m-gru's GRU with
// its backward written out) or libtorch's modules in the reference's op
// order (for tests and benchmarks). CTR-GC's training product
// (RelationMatmul) is dsag's either way.
void SetFastEval(bool enabled);
bool FastEvalEnabled();

// Every parameter and buffer by its reference name, in the reference's
// state_dict order (per module, its parameters then its buffers).
std::vector<std::pair<std::string, torch::Tensor>> NamedState(torch::nn::Module& module);

}  // namespace dsag::classifier
