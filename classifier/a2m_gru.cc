#include "classifier/a2m_gru.h"

#include <algorithm>
#include <cstring>
#include <random>
#include <stdexcept>
#include <string>

namespace dsag::classifier {

namespace nn = torch::nn;

A2mGruImpl::A2mGruImpl(const ArchSpec& spec, int num_class, int num_point)
    : NetworkImpl(spec, num_class, num_point) {
  if (!spec.IsGru()) throw std::invalid_argument("A2mGru: " + spec.arch + " is not an a2m-gru shape");
  if (const std::string why = spec.Check(); !why.empty())
    throw std::invalid_argument("classifier arch " + spec.arch + ": " + why);
  if (num_class < 1 || num_point < 1) throw std::invalid_argument("A2mGru: classes and joints must be positive");
  const int64_t input = static_cast<int64_t>(spec.num_person) * num_point * spec.in_channels;
  const int hidden = spec.channels[0], layers = static_cast<int>(spec.channels.size());
  recurrent_ = register_module("recurrent", nn::GRU(nn::GRUOptions(input, hidden).num_layers(layers)));
  linear1_ = register_module("linear1", nn::Linear(hidden, spec.features));
  linear2_ = register_module("linear2", nn::Linear(spec.features, num_class));
  if (spec.dropout > 0) drop_ = register_module("drop_out", nn::Dropout(spec.dropout));
}

torch::Tensor A2mGruImpl::InitialHidden(const torch::Tensor& x) const {
  const int64_t n = x.size(0);
  const int layers = static_cast<int>(spec_.channels.size()), hidden = spec_.channels[0];
  torch::Tensor h0 = torch::zeros({layers, n, hidden});
  if (spec_.hidden_init == "zeros") return h0;
  const torch::Tensor c = x.detach().to(torch::kCPU).contiguous();
  const int64_t row = c.numel() / std::max<int64_t>(n, 1);
  const auto* bytes = static_cast<const unsigned char*>(c.data_ptr());
  float* h = h0.data_ptr<float>();
  for (int64_t i = 0; i < n; ++i) {
    // FNV-1a over the sequence's input bytes: the same input, the same h0.
    uint64_t key = 0xcbf29ce484222325ull;
    const unsigned char* b = bytes + static_cast<size_t>(i) * row * sizeof(float);
    for (size_t k = 0; k < static_cast<size_t>(row) * sizeof(float); ++k) key = (key ^ b[k]) * 0x100000001b3ull;
    std::mt19937_64 rng(key);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    for (int l = 0; l < layers; ++l)
      for (int j = 0; j < hidden; ++j) h[(static_cast<size_t>(l) * n + i) * hidden + j] = normal(rng);
  }
  return h0;
}

Output A2mGruImpl::Forward(const torch::Tensor& x) { return Forward(x, InitialHidden(x)); }

Output A2mGruImpl::Forward(const torch::Tensor& x, const torch::Tensor& h0) {
  if (x.dim() != 5 || x.size(1) != spec_.in_channels || x.size(3) != num_point_ || x.size(4) != spec_.num_person)
    throw std::invalid_argument("A2mGru: expected input (N, 3, T, " + std::to_string(num_point_) + ", " +
                                std::to_string(spec_.num_person) + ")");
  const int64_t n = x.size(0), t = x.size(2);
  // (N, C, T, V, M) → (T, N, M, V, C) → (T, N, M·V·C).
  const torch::Tensor seq = x.permute({2, 0, 4, 3, 1}).reshape({t, n, -1});
  const torch::Tensor out = std::get<0>(recurrent_->forward(seq, h0));
  const torch::Tensor features = torch::tanh(linear1_(out[t - 1]));
  const torch::Tensor f = drop_ ? drop_(features) : features;
  return {linear2_(f), features};
}

int64_t A2mGruImpl::MacsPerSample() const {
  const int64_t input = static_cast<int64_t>(spec_.num_person) * num_point_ * spec_.in_channels;
  const int64_t hidden = spec_.channels[0];
  int64_t per_step = 0;
  for (size_t l = 0; l < spec_.channels.size(); ++l) per_step += 3 * hidden * ((l == 0 ? input : hidden) + hidden);
  return per_step * spec_.window + hidden * spec_.features + static_cast<int64_t>(spec_.features) * num_class_;
}

}  // namespace dsag::classifier
