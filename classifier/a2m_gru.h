// action2motion's evaluator (Guo et al., ACM MM 2020; EricGuo5513/
// action-to-motion, models/motion_gan.py MotionDiscriminator, which ACTOR and
// MDM reuse to score HumanAct12 and UESTC) in libtorch, with the reference's
// parameter names: recurrent.weight_ih_l0 ... recurrent.bias_hh_l1,
// linear1.{weight,bias} (hidden → 30), linear2.{weight,bias} (30 → classes).
//
// forward: the (N, 3, T, V, M) input flattened to (T, N, M·V·3), every
// frame's joints actor by actor as the reference's (bs, J·3, T) permuted
// input; the GRU's last output → tanh(linear1) = the features →
// linear2 = the logits.
#pragma once

#include <torch/torch.h>

#include "classifier/network.h"

namespace dsag::classifier {

class A2mGruImpl : public NetworkImpl {
 public:
  A2mGruImpl(const ArchSpec& spec, int num_class, int num_point);

  Output Forward(const torch::Tensor& x) override;
  // With the initial hidden state given, (layers, N, hidden) as the
  // reference's `hidden_unit` (tests compare against PyTorch with it).
  Output Forward(const torch::Tensor& x, const torch::Tensor& h0);
  int64_t MacsPerSample() const override;

  // spec.hidden_init's h0 for `x` (N, 3, T, V, M): zeros, or N(0, 1) values
  // drawn per sequence from a generator keyed by that sequence's input
  // values, so the same input gives the same output whatever the batch.
  torch::Tensor InitialHidden(const torch::Tensor& x) const;

 private:
  // With autograd (training; FastEvalEnabled, float on the CPU), FusedGru in
  // a2m_gru.cc: the GRU with its backward through time written out.
  // Eval without autograd (FastEvalEnabled): the GRU's last state (N, hidden)
  // by GruLayer in a2m_gru.cc, the same function as nn::GRU to float rounding.
  torch::Tensor FusedLastState(const torch::Tensor& x, const torch::Tensor& h0);
  // nn::GRU's parameters in its order: weight_ih, weight_hh, bias_ih,
  // bias_hh of each layer.
  std::vector<torch::Tensor> GruWeights() const;

  torch::nn::GRU recurrent_{nullptr};
  torch::nn::Linear linear1_{nullptr}, linear2_{nullptr};
  torch::nn::Dropout drop_{nullptr};
};
TORCH_MODULE(A2mGru);

}  // namespace dsag::classifier
