#include "classifier/a2m_gru.h"

#include "classifier/parallel.h"
#include <cblas.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <stdexcept>
#include <string>

#include "core/blas_threads.h"

namespace dsag::classifier {

namespace nn = torch::nn;

namespace {

// exp for |x| <= 88 as 2^k · p(r), r = x - k·ln 2 in [-ln2/2, ln2/2], p the
// degree-6 Taylor polynomial (relative error below 2e-7): a plain loop of it
// vectorises, where std::exp per element took longer than the whole GRU.
inline float FastExp(float x) {
  x = x > 88.0f ? 88.0f : x;
  x = x < -88.0f ? -88.0f : x;
  // Round to nearest by the 1.5·2^23 trick (SSE2 has no vector round).
  const float k = (x * 1.44269504088896341f + 12582912.0f) - 12582912.0f;
  const float r = x - k * 0.693359375f + k * 2.12194440e-4f;
  float p = 1.0f / 720;
  p = p * r + 1.0f / 120;
  p = p * r + 1.0f / 24;
  p = p * r + 1.0f / 6;
  p = p * r + 0.5f;
  p = p * r + 1.0f;
  p = p * r + 1.0f;
  const int32_t bits = (static_cast<int32_t>(k) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

// One frame of PyTorch's GRU cell for one sequence: a = x W_ihᵀ + b_ih and
// b = h W_hhᵀ + b_hh (3·hidden each, gates r, z, c), h the state, updated,
// and copied to y. Restricted pointers and -fno-trapping-math let GCC
// vectorise it (CMakeLists.txt); an AVX2 clone is picked at load time where
// the CPU has it (12 % faster here), elementwise, so the same values.
// `saved` (4·hidden) receives r, z, c and h W_hcᵀ + b_hc for the backward
// pass (FusedGru).
__attribute__((target_clones("avx2", "default"))) void Gates(const float* __restrict a,
                                                            const float* __restrict b, float* __restrict h,
                                                            float* __restrict y, float* __restrict saved,
                                                            int hidden) {
  const float* __restrict ar = a;
  const float* __restrict az = a + hidden;
  const float* __restrict ac = a + 2 * hidden;
  const float* __restrict br = b;
  const float* __restrict bz = b + hidden;
  const float* __restrict bc = b + 2 * hidden;
  float* __restrict sr = saved;
  float* __restrict sz = saved + hidden;
  float* __restrict sc = saved + 2 * hidden;
  float* __restrict sb = saved + 3 * hidden;
  for (int j = 0; j < hidden; ++j) {
    const float r = 1.0f / (1.0f + FastExp(-(ar[j] + br[j])));
    const float z = 1.0f / (1.0f + FastExp(-(az[j] + bz[j])));
    const float c = 1.0f - 2.0f / (FastExp(2.0f * (ac[j] + r * bc[j])) + 1.0f);
    const float next = (1.0f - z) * c + z * h[j];
    h[j] = next;
    y[j] = next;
    sr[j] = r;
    sz[j] = z;
    sc[j] = c;
    sb[j] = bc[j];
  }
}

// One frame of the cell backwards for one sequence: from ∂h' (dh), the
// saved gates and the previous state hp, the gradients of the input
// projection's pre-activations dgi = (∂r̃, ∂z̃, ∂c̃), of the hidden
// projection's dgh = (∂r̃, ∂z̃, r ⊙ ∂c̃), and z ⊙ ∂h' (the direct part of ∂hp;
// the caller adds dgh · W_hh).
__attribute__((target_clones("avx2", "default"))) void GatesBackward(
    const float* __restrict saved, const float* __restrict hp, const float* __restrict dh, float* __restrict dgi,
    float* __restrict dgh, float* __restrict dhp, int hidden) {
  const float* __restrict sr = saved;
  const float* __restrict sz = saved + hidden;
  const float* __restrict sc = saved + 2 * hidden;
  const float* __restrict sb = saved + 3 * hidden;
  for (int j = 0; j < hidden; ++j) {
    const float r = sr[j], z = sz[j], c = sc[j], d = dh[j];
    const float dc = d * (1.0f - z) * (1.0f - c * c);
    const float dr = dc * sb[j] * r * (1.0f - r);
    const float dz = d * (hp[j] - c) * z * (1.0f - z);
    dgi[j] = dr;
    dgi[hidden + j] = dz;
    dgi[2 * hidden + j] = dc;
    dgh[j] = dr;
    dgh[hidden + j] = dz;
    dgh[2 * hidden + j] = dc * r;
    dhp[j] = d * z;
  }
}

// One GRU layer over `n` sequences of `t` frames, batch-major: x (n·t, in)
// rows (sequence, frame), h (n, hidden) the initial state in, the last state
// out, y (n·t, hidden) every state. PyTorch's cell: r = σ(x W_irᵀ + b_ir +
// h W_hrᵀ + b_hr), z likewise, c = tanh(x W_icᵀ + b_ic + r ⊙ (h W_hcᵀ + b_hc)),
// h' = (1 - z) ⊙ c + z ⊙ h. `gi` (n·t, 3·hidden) and `gh` (n, 3·hidden) are
// scratch; `saved` (n·t, 4·hidden) receives what Gates saves, or is null.
void GruLayer(const float* x, int n, int t, int in, int hidden, const float* w_ih, const float* w_hh,
              const float* b_ih, const float* b_hh, float* h, float* y, float* gi, float* gh, float* saved) {
  const int g = 3 * hidden;
  std::vector<float> scratch(saved ? 0 : static_cast<size_t>(4) * hidden);
  for (int row = 0; row < n * t; ++row) std::memcpy(gi + static_cast<size_t>(row) * g, b_ih, g * sizeof(float));
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, n * t, g, in, 1.0f, x, in, w_ih, in, 1.0f, gi, g);
  for (int step = 0; step < t; ++step) {
    for (int i = 0; i < n; ++i) std::memcpy(gh + static_cast<size_t>(i) * g, b_hh, g * sizeof(float));
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, n, g, hidden, 1.0f, h, hidden, w_hh, hidden, 1.0f, gh, g);
    for (int i = 0; i < n; ++i) {
      const size_t row = static_cast<size_t>(i) * t + step;
      Gates(gi + row * g, gh + static_cast<size_t>(i) * g, h + static_cast<size_t>(i) * hidden, y + row * hidden,
            saved ? saved + row * 4 * hidden : scratch.data(), hidden);
    }
  }
}

// The sequences go to ATen's threads in groups of a fixed size, so that
// every product has the same shape (and rounds the same) whatever the thread
// count.
constexpr int64_t kGroup = 8;

// Every layer of the GRU over x (N, T, In) batch-major from h0 (L, N, H),
// the weights nn::GRU's (w_ih, w_hh, b_ih, b_hh per layer, contiguous):
// ys (L, N, T, H) receives every state, `saved` (L, N, T, 4, H) what Gates
// saves or is null. The sequences go to ATen's threads in groups of kGroup.
void GruForward(const torch::Tensor& x, const torch::Tensor& h0, const std::vector<torch::Tensor>& w, float* ys,
                float* saved) {
  const int64_t n = x.size(0), t = x.size(1), in0 = x.size(2);
  const int64_t layers = h0.size(0), hidden = h0.size(2), g = 3 * hidden;
  const core::SingleThreadedBlas single_threaded_blas;
  at::parallel_for(0, (n + kGroup - 1) / kGroup, 1, [&](int64_t first, int64_t end) {
    for (int64_t group = first; group < end; ++group) {
      const int64_t lo = group * kGroup, m = std::min(n, lo + kGroup) - lo;
      std::vector<float> gi(static_cast<size_t>(m * t * g)), gh(static_cast<size_t>(m * g)),
          h(static_cast<size_t>(m * hidden));
      for (int64_t l = 0; l < layers; ++l) {
        std::memcpy(h.data(), h0.data_ptr<float>() + (l * n + lo) * hidden, m * hidden * sizeof(float));
        const int64_t width = l == 0 ? in0 : hidden;
        const float* input = l == 0 ? x.data_ptr<float>() + lo * t * in0 : ys + ((l - 1) * n + lo) * t * hidden;
        GruLayer(input, static_cast<int>(m), static_cast<int>(t), static_cast<int>(width), static_cast<int>(hidden),
                 w[4 * l].data_ptr<float>(), w[4 * l + 1].data_ptr<float>(), w[4 * l + 2].data_ptr<float>(),
                 w[4 * l + 3].data_ptr<float>(), h.data(), ys + (l * n + lo) * t * hidden, gi.data(), gh.data(),
                 saved ? saved + (l * n + lo) * t * 4 * hidden : nullptr);
      }
    }
  });
}

// The GRU of nn::GRU's parameters (w_ih, w_hh, b_ih, b_hh per layer) in
// training: forward as GruLayer, saving every frame's gates; backward
// through time written out (GatesBackward, one sgemm per frame for ∂h, and
// one per block of weight rows for the weight gradients over all frames).
// seq (N, T, In) batch-major, h0 (L, N, H) → the last layer's last state
// (N, H). h0 gets no gradient (the evaluator draws it from the input).
class FusedGru : public torch::autograd::Function<FusedGru> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& seq,
                               const torch::Tensor& h0, at::TensorList weights) {
    const int64_t n = seq.size(0), t = seq.size(1), layers = h0.size(0), hidden = h0.size(2);
    const torch::Tensor x = seq.contiguous(), h_in = h0.contiguous();
    std::vector<torch::Tensor> w;
    for (const torch::Tensor& v : weights) w.push_back(v.contiguous());
    torch::Tensor ys = torch::empty({layers, n, t, hidden}), saved = torch::empty({layers, n, t, 4, hidden});
    GruForward(x, h_in, w, ys.data_ptr<float>(), saved.data_ptr<float>());
    std::vector<torch::Tensor> keep = {x, h_in, ys, saved};
    keep.insert(keep.end(), w.begin(), w.end());
    ctx->save_for_backward(keep);
    return ys[layers - 1].select(1, t - 1).clone();
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto keep = ctx->get_saved_variables();
    const torch::Tensor &x = keep[0], &h0 = keep[1], &ys = keep[2], &saved = keep[3];
    const int64_t n = x.size(0), t = x.size(1), in0 = x.size(2);
    const int64_t layers = h0.size(0), hidden = h0.size(2), g = 3 * hidden;
    // ∂ of the current layer's every state, (N, T, H): the top layer's last.
    torch::Tensor dy = torch::zeros({n, t, hidden});
    dy.select(1, t - 1).copy_(grads[0]);
    torch::autograd::variable_list out(2 + 4 * layers);
    const core::SingleThreadedBlas single_threaded_blas;
    for (int64_t l = layers - 1; l >= 0; --l) {
      const int64_t width = l == 0 ? in0 : hidden;
      const torch::Tensor input = l == 0 ? x : ys[l - 1];
      const torch::Tensor &w_ih = keep[4 + 4 * l], &w_hh = keep[5 + 4 * l];
      // Every frame's previous state: h0, then the states but the last.
      const torch::Tensor prev = torch::cat({h0[l].unsqueeze(1), ys[l].narrow(1, 0, t - 1)}, 1).contiguous();
      torch::Tensor dgi = torch::empty({n, t, g}), dgh = torch::empty({n, t, g});
      const float* dyp = dy.data_ptr<float>();
      const float* pp = prev.data_ptr<float>();
      const float* sp = saved[l].data_ptr<float>();
      float* dip = dgi.data_ptr<float>();
      float* dhp = dgh.data_ptr<float>();
      at::parallel_for(0, (n + kGroup - 1) / kGroup, 1, [&](int64_t first, int64_t end) {
        for (int64_t group = first; group < end; ++group) {
          const int64_t lo = group * kGroup, m = std::min(n, lo + kGroup) - lo;
          std::vector<float> carry(static_cast<size_t>(m * hidden), 0.0f), dh(static_cast<size_t>(hidden));
          for (int64_t step = t - 1; step >= 0; --step) {
            for (int64_t i = 0; i < m; ++i) {
              const int64_t row = (lo + i) * t + step;
              float* c = carry.data() + i * hidden;
              for (int64_t j = 0; j < hidden; ++j) dh[j] = dyp[row * hidden + j] + c[j];
              GatesBackward(sp + row * 4 * hidden, pp + row * hidden, dh.data(), dip + row * g, dhp + row * g, c,
                            static_cast<int>(hidden));
            }
            // carry += dgh(step) · W_hh, the rows of this frame t·g apart.
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, static_cast<int>(m), static_cast<int>(hidden),
                        static_cast<int>(g), 1.0f, dhp + (lo * t + step) * g, static_cast<int>(t * g),
                        w_hh.data_ptr<float>(), static_cast<int>(hidden), 1.0f, carry.data(), static_cast<int>(hidden));
          }
        }
      });
      // Weight gradients over all N·T frames, blocks of rows on the threads.
      torch::Tensor dw_ih = torch::empty({g, width}), dw_hh = torch::empty({g, hidden});
      torch::Tensor db_ih = torch::empty({g}), db_hh = torch::empty({g});
      const float* ip = input.data_ptr<float>();
      const int64_t rows = n * t;
      constexpr int64_t kRows = 32;
      at::parallel_for(0, (g + kRows - 1) / kRows, 1, [&](int64_t first, int64_t end) {
        for (int64_t block = first; block < end; ++block) {
          const int64_t r0 = block * kRows, rb = std::min(g, r0 + kRows) - r0;
          cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, static_cast<int>(rb), static_cast<int>(width),
                      static_cast<int>(rows), 1.0f, dip + r0, static_cast<int>(g), ip, static_cast<int>(width), 0.0f,
                      dw_ih.data_ptr<float>() + r0 * width, static_cast<int>(width));
          cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, static_cast<int>(rb), static_cast<int>(hidden),
                      static_cast<int>(rows), 1.0f, dhp + r0, static_cast<int>(g), pp, static_cast<int>(hidden), 0.0f,
                      dw_hh.data_ptr<float>() + r0 * hidden, static_cast<int>(hidden));
          float* bi = db_ih.data_ptr<float>() + r0;
          float* bh = db_hh.data_ptr<float>() + r0;
          std::fill(bi, bi + rb, 0.0f);
          std::fill(bh, bh + rb, 0.0f);
          for (int64_t row = 0; row < rows; ++row)
            for (int64_t j = 0; j < rb; ++j) {
              bi[j] += dip[row * g + r0 + j];
              bh[j] += dhp[row * g + r0 + j];
            }
        }
      });
      out[2 + 4 * l] = dw_ih;
      out[3 + 4 * l] = dw_hh;
      out[4 + 4 * l] = db_ih;
      out[5 + 4 * l] = db_hh;
      if (l == 0 && !ctx->needs_input_grad(0)) break;
      // ∂ of this layer's input (the layer below's states, or seq): dgi · W_ih.
      torch::Tensor dx = torch::empty({n, t, width});
      at::parallel_for(0, (n + kGroup - 1) / kGroup, 1, [&](int64_t first, int64_t end) {
        for (int64_t group = first; group < end; ++group) {
          const int64_t lo = group * kGroup, m = std::min(n, lo + kGroup) - lo;
          cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, static_cast<int>(m * t), static_cast<int>(width),
                      static_cast<int>(g), 1.0f, dip + lo * t * g, static_cast<int>(g), w_ih.data_ptr<float>(),
                      static_cast<int>(width), 0.0f, dx.data_ptr<float>() + lo * t * width, static_cast<int>(width));
        }
      });
      if (l == 0) out[0] = dx;
      dy = dx;
    }
    return out;
  }
};

}  // namespace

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
  // Each sequence's state depends on its own input alone, so they are drawn
  // on libtorch's threads.
  at::parallel_for(0, n, 1, [&](int64_t lo, int64_t hi) {
    for (int64_t i = lo; i < hi; ++i) {
      // FNV-1a over the sequence's input bytes: the same input, the same h0.
      uint64_t key = 0xcbf29ce484222325ull;
      const unsigned char* b = bytes + static_cast<size_t>(i) * row * sizeof(float);
      for (size_t k = 0; k < static_cast<size_t>(row) * sizeof(float); ++k) key = (key ^ b[k]) * 0x100000001b3ull;
      std::mt19937_64 rng(key);
      std::normal_distribution<float> normal(0.0f, 1.0f);
      for (int l = 0; l < layers; ++l)
        for (int j = 0; j < hidden; ++j) h[(static_cast<size_t>(l) * n + i) * hidden + j] = normal(rng);
    }
  });
  return h0;
}

Output A2mGruImpl::Forward(const torch::Tensor& x) { return Forward(x, InitialHidden(x)); }

Output A2mGruImpl::Forward(const torch::Tensor& x, const torch::Tensor& h0) {
  if (x.dim() != 5 || x.size(1) != spec_.in_channels || x.size(3) != num_point_ || x.size(4) != spec_.num_person)
    throw std::invalid_argument("A2mGru: expected input (N, 3, T, " + std::to_string(num_point_) + ", " +
                                std::to_string(spec_.num_person) + ")");
  const int64_t n = x.size(0), t = x.size(2);
  torch::Tensor last;
  if (!is_training() && FastEvalEnabled() && !torch::GradMode::is_enabled()) {
    last = FusedLastState(x, h0);
  } else if (FastEvalEnabled() && x.is_cpu() && x.scalar_type() == torch::kFloat32) {
    // Batch-major: (N, C, T, V, M) → (N, T, M, V, C) → (N, T, M·V·C).
    // As a TensorList, so that autograd sees each weight as an input.
    const std::vector<torch::Tensor> weights = GruWeights();
    last = FusedGru::apply(x.permute({0, 2, 4, 3, 1}).reshape({n, t, -1}), h0.to(torch::kFloat32),
                           at::TensorList(weights));
  } else {
    // (N, C, T, V, M) → (T, N, M, V, C) → (T, N, M·V·C).
    const torch::Tensor seq = x.permute({2, 0, 4, 3, 1}).reshape({t, n, -1});
    last = std::get<0>(recurrent_->forward(seq, h0))[t - 1];
  }
  const torch::Tensor features = torch::tanh(linear1_(last));
  const torch::Tensor f = drop_ ? drop_(features) : features;
  return {linear2_(f), features};
}

std::vector<torch::Tensor> A2mGruImpl::GruWeights() const {
  std::vector<torch::Tensor> w;
  const auto params = recurrent_->named_parameters(/*recurse=*/false);
  for (size_t l = 0; l < spec_.channels.size(); ++l) {
    const std::string k = std::to_string(l);
    for (const char* name : {"weight_ih_l", "weight_hh_l", "bias_ih_l", "bias_hh_l"}) w.push_back(params[name + k]);
  }
  return w;
}

torch::Tensor A2mGruImpl::FusedLastState(const torch::Tensor& x, const torch::Tensor& h0) {
  const int64_t n = x.size(0), t = x.size(2), layers = static_cast<int64_t>(spec_.channels.size());
  // Batch-major: (N, C, T, V, M) → (N, T, M, V, C) → (N, T, M·V·C), one sequence's frames contiguous.
  const torch::Tensor seq = x.permute({0, 2, 4, 3, 1}).contiguous().to(torch::kFloat32).reshape({n, t, -1});
  std::vector<torch::Tensor> w = GruWeights();
  for (torch::Tensor& v : w) v = v.contiguous();
  torch::Tensor ys = torch::empty({layers, n, t, spec_.channels[0]});
  GruForward(seq, h0.to(torch::kFloat32).contiguous(), w, ys.data_ptr<float>(), nullptr);
  return ys[layers - 1].select(1, t - 1).clone();
}

int64_t A2mGruImpl::MacsPerSample() const {
  const int64_t input = static_cast<int64_t>(spec_.num_person) * num_point_ * spec_.in_channels;
  const int64_t hidden = spec_.channels[0];
  int64_t per_step = 0;
  for (size_t l = 0; l < spec_.channels.size(); ++l) per_step += 3 * hidden * ((l == 0 ? input : hidden) + hidden);
  return per_step * spec_.window + hidden * spec_.features + static_cast<int64_t>(spec_.features) * num_class_;
}

}  // namespace dsag::classifier
