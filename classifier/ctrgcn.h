// CTR-GCN (Chen et al., ICCV 2021) in libtorch, module for module as
// Uason-Chen/CTR-GCN model/ctrgcn.py builds it, with the same parameter and
// buffer names ("l1.gcn1.convs.0.conv1.weight", "l5.tcn1.branches.2.4.bn...",
// "data_bn.running_mean", "fc.weight"), so a state_dict saved by the
// reference loads here and ours loads there.
#pragma once

#include <torch/torch.h>

#include <utility>
#include <vector>

#include "classifier/arch.h"
#include "classifier/network.h"

namespace dsag::classifier {

// Output::features: the pooled (N, C_last) before the final layer.
class CtrGcnImpl : public NetworkImpl {
 public:
  // `graph`: (3, V, V) from SpatialGraph; V = num_point.
  CtrGcnImpl(const ArchSpec& spec, int num_class, int num_point, const std::vector<float>& graph);

  // x: (N, C=3, T, V, M) float32.
  Output Forward(const torch::Tensor& x) override;
  torch::Tensor forward(const torch::Tensor& x) { return Forward(x).logits; }
  int64_t MacsPerSample() const override;

 private:
  torch::nn::BatchNorm1d data_bn_{nullptr};
  std::vector<std::shared_ptr<torch::nn::Module>> units_;
  torch::nn::Linear fc_{nullptr};
  torch::nn::Dropout drop_{nullptr};
};
TORCH_MODULE(CtrGcn);


// The reference's initialisation (conv_init, bn_init, weights_init,
// fc ~ N(0, 2/num_class)), drawn from libtorch's generator: seed it first.
void InitLikeReference(CtrGcnImpl& model);

// CTR-GC's product einsum('ncuv,nctv->nctu'), x · rᵀ over the last two
// dimensions of x (N, C, T, V) and r (N, C, U, V), with autograd. Float CPU
// tensors take one sgemm per (n, c) on ATen's threads, forward and backward
// (ATen's CPU bmm without MKL runs the batch on one thread); others take
// torch::matmul.
torch::Tensor RelationMatmul(const torch::Tensor& x, const torch::Tensor& r);


}  // namespace dsag::classifier
