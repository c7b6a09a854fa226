#include "classifier/ctrgcn.h"

#include "classifier/parallel.h"
#include <cblas.h>

#include <cmath>
#include <stdexcept>

#include "core/blas_threads.h"

namespace dsag::classifier {
namespace nn = torch::nn;
namespace {

bool g_fast_eval = true;

// Eval-mode batch norm as y = x · scale + shift per channel.
std::pair<torch::Tensor, torch::Tensor> BnAffine(nn::BatchNorm2dImpl& bn) {
  const torch::Tensor scale = bn.weight / torch::sqrt(bn.running_var + bn.options.eps());
  return {scale, bn.bias - bn.running_mean * scale};
}

// Eval-mode conv followed by bn, as one convolution with the batch norm
// folded into its weights and bias: (weight, bias).
std::pair<torch::Tensor, torch::Tensor> FoldBn(const nn::Conv2dImpl& conv, nn::BatchNorm2dImpl& bn) {
  const auto [scale, shift] = BnAffine(bn);
  return {conv.weight * scale.view({-1, 1, 1, 1}), conv.bias * scale + shift};
}

// conv then bn in eval mode, as one convolution with the conv's own stride,
// padding and dilation.
torch::Tensor FoldedConv(const nn::Conv2dImpl& conv, nn::BatchNorm2dImpl& bn, const torch::Tensor& x) {
  const auto [weight, bias] = FoldBn(conv, bn);
  const auto& o = conv.options;
  return torch::conv2d(x, weight, bias, o.stride(), c10::get<torch::ExpandingArray<2>>(o.padding()),
                       o.dilation());
}

// c[i] = op(a[i]) · op(b[i]) for i < batch, row-major, each product one
// single-threaded sgemm, the products spread over ATen's threads. ATen's CPU
// bmm without MKL multiplies the batch one matrix after another on one
// thread; CTR-GC's (T × V)·(V × V) products are small, many and independent.
// Every product has the same shape whatever the thread count, so the sums
// round the same on one thread or many.
void BatchedSgemm(CBLAS_TRANSPOSE ta, CBLAS_TRANSPOSE tb, int64_t batch, int m, int n, int k, const float* a,
                  int lda, int64_t a_step, const float* b, int ldb, int64_t b_step, float* c) {
  const core::SingleThreadedBlas single_threaded_blas;
  at::parallel_for(0, batch, 1, [&](int64_t lo, int64_t hi) {
    for (int64_t i = lo; i < hi; ++i)
      cblas_sgemm(CblasRowMajor, ta, tb, m, n, k, 1.0f, a + i * a_step, lda, b + i * b_step, ldb, 0.0f,
                  c + i * static_cast<int64_t>(m) * n, n);
  });
}

// CTR-GC's einsum('ncuv,nctv->nctu') in training: y = x · rᵀ per (n, c), x
// (N, C, T, V), r (N, C, U, V), with its two backward products batched the
// same way (∂x = ∂y · r, ∂r = ∂yᵀ · x).
class RelationProduct : public torch::autograd::Function<RelationProduct> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& r) {
    const torch::Tensor xc = x.contiguous(), rc = r.contiguous();
    ctx->save_for_backward({xc, rc});
    const int64_t t = x.size(2), v = x.size(3), u = r.size(2), batch = x.size(0) * x.size(1);
    torch::Tensor y = torch::empty({x.size(0), x.size(1), t, u}, x.options());
    BatchedSgemm(CblasNoTrans, CblasTrans, batch, static_cast<int>(t), static_cast<int>(u), static_cast<int>(v),
                 xc.data_ptr<float>(), static_cast<int>(v), t * v, rc.data_ptr<float>(), static_cast<int>(v), u * v,
                 y.data_ptr<float>());
    return y;
  }
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &x = saved[0], &r = saved[1];
    const torch::Tensor g = grads[0].contiguous();
    const int64_t t = x.size(2), v = x.size(3), u = r.size(2), batch = x.size(0) * x.size(1);
    torch::Tensor gx = torch::empty_like(x), gr = torch::empty_like(r);
    // ∂x (T × V) = ∂y (T × U) · r (U × V); ∂r (U × V) = ∂yᵀ (U × T) · x (T × V).
    BatchedSgemm(CblasNoTrans, CblasNoTrans, batch, static_cast<int>(t), static_cast<int>(v), static_cast<int>(u),
                 g.data_ptr<float>(), static_cast<int>(u), t * u, r.data_ptr<float>(), static_cast<int>(v), u * v,
                 gx.data_ptr<float>());
    BatchedSgemm(CblasTrans, CblasNoTrans, batch, static_cast<int>(u), static_cast<int>(v), static_cast<int>(t),
                 g.data_ptr<float>(), static_cast<int>(u), t * u, x.data_ptr<float>(), static_cast<int>(v), t * v,
                 gr.data_ptr<float>());
    return {gx, gr};
  }
};


// CTR-GC's product without its (N, O, V, V) relation tensor in memory:
// y[n·O + o] (+)= x[n·O + o] · M[n, o]ᵀ, x (N·O, T, V), y (N·O, T, V), with
// M[n, o] = Σ_k w[o, k] · r[n, k] (w (O, K), r (N, K, V·V)). The caller
// puts conv4's bias and the graph into the sum as extra rows of r (ones, A)
// and columns of w (b, 1). For each n and block of channels, the block's
// matrices are formed by one sgemm into a buffer that stays in cache, then
// each is applied by one sgemm: the same sums as conv4, "+ A" and the
// batched product, without writing and re-reading N·O·V·V values.
void RelationMatmulNT(const torch::Tensor& x, const torch::Tensor& r, const torch::Tensor& w,
                      torch::Tensor& y) {
  const int64_t no = x.size(0), t = x.size(1), v = x.size(2), outs = w.size(0), kk = w.size(1);
  const int64_t vv = v * v, n = no / outs;
  constexpr int64_t kBlock = 8;
  const int64_t blocks = (outs + kBlock - 1) / kBlock;
  const float beta = y.defined() ? 1.0f : 0.0f;
  if (!y.defined()) y = torch::empty({no, t, v}, x.options());
  const torch::Tensor wc = w.contiguous(), rc = r.contiguous();
  const float* xp = x.data_ptr<float>();
  const float* rp = rc.data_ptr<float>();
  const float* wp = wc.data_ptr<float>();
  float* yp = y.data_ptr<float>();
  const core::SingleThreadedBlas single_threaded_blas;
  at::parallel_for(0, n * blocks, 1, [&](int64_t lo, int64_t hi) {
    std::vector<float> m(static_cast<size_t>(kBlock * vv));
    for (int64_t job = lo; job < hi; ++job) {
      const int64_t b = job / blocks, o0 = (job % blocks) * kBlock, ob = std::min(kBlock, outs - o0);
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, static_cast<int>(ob), static_cast<int>(vv),
                  static_cast<int>(kk), 1.0f, wp + o0 * kk, static_cast<int>(kk), rp + b * kk * vv,
                  static_cast<int>(vv), 0.0f, m.data(), static_cast<int>(vv));
      for (int64_t j = 0; j < ob; ++j) {
        const int64_t i = b * outs + o0 + j;
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, static_cast<int>(t), static_cast<int>(v),
                    static_cast<int>(v), 1.0f, xp + i * t * v, static_cast<int>(v), m.data() + j * vv,
                    static_cast<int>(v), beta, yp + i * t * v, static_cast<int>(v));
      }
    }
  });
}

// A 1x1 convolution's weight as a (out, in) matrix.
torch::Tensor Matrix(const nn::Conv2d& conv) { return conv->weight.flatten(1); }

nn::Conv2d Conv(int in, int out, int kt = 1, int stride = 1, int pad = 0, int dilation = 1) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, {kt, 1})
                        .stride({stride, 1})
                        .padding({pad, 0})
                        .dilation({dilation, 1}));
}

// TemporalConv: conv (k, 1) with dilation + bn.
class TemporalConvImpl : public nn::Module {
 public:
  TemporalConvImpl(int in, int out, int kernel, int stride, int dilation) {
    const int pad = (kernel + (kernel - 1) * (dilation - 1) - 1) / 2;
    conv = register_module("conv", Conv(in, out, kernel, stride, pad, dilation));
    bn = register_module("bn", nn::BatchNorm2d(out));
  }
  torch::Tensor forward(const torch::Tensor& x) { return bn(conv(x)); }
  nn::Conv2d conv{nullptr};
  nn::BatchNorm2d bn{nullptr};
};
TORCH_MODULE(TemporalConv);

// MultiScale_TemporalConv(out, out, kernel_size=5, dilations=[1, 2],
// residual=False): two dilated branches, a max-pool branch and a 1x1 branch.
class MultiScaleTemporalConvImpl : public nn::Module {
 public:
  MultiScaleTemporalConvImpl(int in, int out, int kernel, int stride,
                             const std::vector<int>& dilations) {
    const int num_branches = static_cast<int>(dilations.size()) + 2;
    const int bc = out / num_branches;
    branches = register_module("branches", nn::ModuleList());
    for (int d : dilations) {
      branches->push_back(nn::Sequential(Conv(in, bc), nn::BatchNorm2d(bc),
                                         nn::ReLU(nn::ReLUOptions(true)),
                                         TemporalConv(bc, bc, kernel, stride, d)));
    }
    branches->push_back(nn::Sequential(
        Conv(in, bc), nn::BatchNorm2d(bc), nn::ReLU(nn::ReLUOptions(true)),
        nn::MaxPool2d(nn::MaxPool2dOptions({3, 1}).stride({stride, 1}).padding({1, 0})),
        nn::BatchNorm2d(bc)));
    branches->push_back(nn::Sequential(Conv(in, bc, 1, stride), nn::BatchNorm2d(bc)));
    for (const auto& b : *branches) seqs.push_back(std::dynamic_pointer_cast<nn::SequentialImpl>(b));
  }
  torch::Tensor forward(const torch::Tensor& x) {
    if (!is_training() && g_fast_eval) return FastEval(x);
    std::vector<torch::Tensor> outs;
    outs.reserve(seqs.size());
    for (auto& s : seqs) outs.push_back(s->forward(x));
    return torch::cat(outs, 1);
  }
  // The same function in eval mode: the four branches' 1x1 convolutions as
  // one (their batch norms folded in; the last branch's stride taken as every
  // stride-th frame of it, which a 1x1 convolution without padding equals),
  // the temporal convolutions' batch norms folded in.
  torch::Tensor FastEval(const torch::Tensor& x) {
    const int64_t nb = static_cast<int64_t>(seqs.size());
    std::vector<torch::Tensor> weights, biases;
    for (auto& s : seqs) {
      auto [weight, bias] = FoldBn(*(*s)[0]->as<nn::Conv2dImpl>(), *(*s)[1]->as<nn::BatchNorm2dImpl>());
      weights.push_back(std::move(weight));
      biases.push_back(std::move(bias));
    }
    const int64_t bc = weights[0].size(0);
    const torch::Tensor h = torch::conv2d(x, torch::cat(weights), torch::cat(biases));
    h.narrow(1, 0, (nb - 1) * bc).relu_();
    std::vector<torch::Tensor> outs;
    outs.reserve(seqs.size());
    for (int64_t i = 0; i + 2 < nb; ++i) {
      auto* temporal = (*seqs[i])[3]->as<TemporalConvImpl>();
      outs.push_back(FoldedConv(*temporal->conv, *temporal->bn, h.narrow(1, i * bc, bc)));
    }
    const torch::Tensor pooled = (*seqs[nb - 2])[3]->as<nn::MaxPool2dImpl>()->forward(h.narrow(1, (nb - 2) * bc, bc));
    const auto [ps, pt] = BnAffine(*(*seqs[nb - 2])[4]->as<nn::BatchNorm2dImpl>());
    outs.push_back(torch::addcmul(pt.view({1, bc, 1, 1}), pooled, ps.view({1, bc, 1, 1})));
    torch::Tensor last = h.narrow(1, (nb - 1) * bc, bc);
    const int64_t stride = (*seqs[nb - 1])[0]->as<nn::Conv2dImpl>()->options.stride()->at(0);
    if (stride > 1) last = last.slice(2, 0, h.size(2), stride);
    outs.push_back(last);
    return torch::cat(outs, 1);
  }
  nn::ModuleList branches{nullptr};
  std::vector<std::shared_ptr<nn::SequentialImpl>> seqs;
};
TORCH_MODULE(MultiScaleTemporalConv);

// CTRGC: channel-wise topology refinement of one graph subset.
class CtrgcImpl : public nn::Module {
 public:
  CtrgcImpl(int in, int out) {
    const int rel = (in == 3 || in == 9) ? 8 : in / 8;
    conv1 = register_module("conv1", Conv(in, rel));
    conv2 = register_module("conv2", Conv(in, rel));
    conv3 = register_module("conv3", Conv(in, out));
    conv4 = register_module("conv4", Conv(rel, out));
  }
  // x (N, C, T, V); a (V, V); alpha (1).
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& a, const torch::Tensor& alpha) {
    // conv1(x).mean(-2) == conv1(x.mean(-2)) for a 1x1 convolution: average
    // over time first (T times fewer multiply-adds, the same value).
    const torch::Tensor xm = x.mean(-2, /*keepdim=*/true);  // (N, C, 1, V)
    const torch::Tensor x1 = conv1(xm).squeeze(-2);         // (N, R, V)
    const torch::Tensor x2 = conv2(xm).squeeze(-2);
    const torch::Tensor x3 = conv3(x);                       // (N, O, T, V)
    torch::Tensor rel = torch::tanh(x1.unsqueeze(-1) - x2.unsqueeze(-2));  // (N, R, V, V)
    rel = conv4(rel) * alpha + a.unsqueeze(0).unsqueeze(0);               // (N, O, U, V)
    // einsum('ncuv,nctv->nctu'): for each (n, c), x3[t, v] · rel[u, v]ᵀ.
    return RelationMatmul(x3, rel);
  }
  nn::Conv2d conv1{nullptr}, conv2{nullptr}, conv3{nullptr}, conv4{nullptr};
};
TORCH_MODULE(Ctrgc);

// unit_gcn: the three CTRGCs summed, bn, residual "down", relu.
class UnitGcnImpl : public nn::Module {
 public:
  UnitGcnImpl(int in, int out, const torch::Tensor& graph) {
    const int subsets = static_cast<int>(graph.size(0));
    convs = register_module("convs", nn::ModuleList());
    for (int i = 0; i < subsets; ++i) {
      auto c = Ctrgc(in, out);
      convs->push_back(c);
      ctrgcs.push_back(c.ptr());
    }
    if (in != out) down = register_module("down", nn::Sequential(Conv(in, out), nn::BatchNorm2d(out)));
    PA = register_parameter("PA", graph.clone());
    alpha = register_parameter("alpha", torch::zeros({1}));
    bn = register_module("bn", nn::BatchNorm2d(out));
  }
  torch::Tensor forward(const torch::Tensor& x) {
    if (!is_training() && g_fast_eval) return FastEval(x);
    torch::Tensor y;
    for (size_t i = 0; i < ctrgcs.size(); ++i) {
      torch::Tensor z = ctrgcs[i]->forward(x, PA[i], alpha);
      y = y.defined() ? z + y : z;
    }
    y = bn(y);
    y = down ? y + down->forward(x) : y + x;
    return torch::relu(y);
  }
  // The same function in eval mode, reordered for speed: the time mean
  // before conv1/conv2, alpha and conv4's bias folded into conv4's weights,
  // unit_gcn's batch norm folded into conv3, conv4 and the V x V products
  // fused so that the (N, O, V, V) relation tensor is never stored
  // (RelationMatmulNT), the residual's batch norm folded into its
  // convolution.
  torch::Tensor FastEval(const torch::Tensor& x) {
    const int64_t n = x.size(0), cin = x.size(1), t = x.size(2), v = x.size(3);
    const auto [scale, shift] = BnAffine(*bn);
    const torch::Tensor xm = x.mean(2);                        // (N, Cin, V)
    const torch::Tensor xf = x.reshape({n, cin, t * v});       // (N, Cin, T·V)
    torch::Tensor y;
    // The extra row of r and column of W4 that carry conv4's bias and the
    // graph into RelationMatmulNT's sum (the same for every subset).
    const torch::Tensor ones_row = torch::ones({n, 1, v * v}, x.options());
    const torch::Tensor ones_col = torch::ones({ctrgcs.front()->conv3->weight.size(0), 1}, x.options());
    for (size_t i = 0; i < ctrgcs.size(); ++i) {
      CtrgcImpl& g = *ctrgcs[i];
      const int64_t out = g.conv3->weight.size(0), rel = g.conv1->weight.size(0);
      const torch::Tensor x1 = torch::matmul(Matrix(g.conv1), xm) + g.conv1->bias.view({1, rel, 1});
      const torch::Tensor x2 = torch::matmul(Matrix(g.conv2), xm) + g.conv2->bias.view({1, rel, 1});
      const torch::Tensor r = torch::tanh(x1.unsqueeze(-1) - x2.unsqueeze(-2));  // (N, R, V, V)
      // x3 with the batch norm's scale folded in: (N·O, T, V).
      const torch::Tensor x3 = torch::conv2d(x, g.conv3->weight * scale.view({out, 1, 1, 1}),
                                             g.conv3->bias * scale)
                                   .view({n * out, t, v});
      // y += x3 · Mᵀ with M = alpha · (W4 r + b4) + A, summed over the subsets
      // in place: r gains a row of ones and one of A, W4 the columns b4 and 1.
      const torch::Tensor rows =
          torch::cat({r.view({n, rel, v * v}), ones_row, PA[i].reshape({1, 1, v * v}).expand({n, 1, v * v})}, 1);
      const torch::Tensor w =
          torch::cat({(alpha * g.conv4->weight).view({out, rel}), (alpha * g.conv4->bias).view({out, 1}), ones_col}, 1);
      RelationMatmulNT(x3, rows, w, y);
    }
    const int64_t out = y.size(0) / n;
    y = y.view({n, out, t, v});
    y += shift.view({1, out, 1, 1});
    if (down) {
      y += FoldedConv(*down[0]->as<nn::Conv2dImpl>(), *down[1]->as<nn::BatchNorm2dImpl>(), x);
    } else {
      y += x;
    }
    return y.relu_();
  }

  nn::ModuleList convs{nullptr};
  std::vector<std::shared_ptr<CtrgcImpl>> ctrgcs;
  nn::Sequential down{nullptr};
  torch::Tensor PA, alpha;
  nn::BatchNorm2d bn{nullptr};
};
TORCH_MODULE(UnitGcn);

// unit_tcn(kernel_size=1, stride): the unit's residual when shapes change.
class UnitTcnImpl : public nn::Module {
 public:
  UnitTcnImpl(int in, int out, int stride) {
    conv = register_module("conv", Conv(in, out, 1, stride));
    bn = register_module("bn", nn::BatchNorm2d(out));
  }
  torch::Tensor forward(const torch::Tensor& x) { return bn(conv(x)); }
  nn::Conv2d conv{nullptr};
  nn::BatchNorm2d bn{nullptr};
};
TORCH_MODULE(UnitTcn);

// TCN_GCN_unit(kernel_size=5, dilations=[1, 2]).
class TcnGcnUnitImpl : public nn::Module {
 public:
  enum class Residual { kNone, kIdentity, kTcn };
  TcnGcnUnitImpl(int in, int out, const torch::Tensor& graph, int stride, bool residual) {
    gcn1 = register_module("gcn1", UnitGcn(in, out, graph));
    tcn1 = register_module("tcn1", MultiScaleTemporalConv(out, out, 5, stride, std::vector<int>{1, 2}));
    if (!residual) {
      kind = Residual::kNone;
    } else if (in == out && stride == 1) {
      kind = Residual::kIdentity;
    } else {
      kind = Residual::kTcn;
      res = register_module("residual", UnitTcn(in, out, stride));
    }
  }
  torch::Tensor forward(const torch::Tensor& x) {
    torch::Tensor y = tcn1(gcn1(x));
    if (!is_training() && g_fast_eval) {  // In place, the residual's batch norm folded.
      if (kind == Residual::kIdentity) y += x;
      if (kind == Residual::kTcn) y += FoldedConv(*res->conv, *res->bn, x);
      return y.relu_();
    }
    if (kind == Residual::kIdentity) y = y + x;
    if (kind == Residual::kTcn) y = y + res(x);
    return torch::relu(y);
  }
  UnitGcn gcn1{nullptr};
  MultiScaleTemporalConv tcn1{nullptr};
  UnitTcn res{nullptr};
  Residual kind = Residual::kNone;
};
TORCH_MODULE(TcnGcnUnit);

}  // namespace

torch::Tensor RelationMatmul(const torch::Tensor& x, const torch::Tensor& r) {
  if (x.is_cpu() && r.is_cpu() && x.scalar_type() == torch::kFloat32 && r.scalar_type() == torch::kFloat32 &&
      x.dim() == 4 && r.dim() == 4 && x.size(0) == r.size(0) && x.size(1) == r.size(1) && x.size(3) == r.size(3))
    return RelationProduct::apply(x, r);
  return torch::matmul(x, r.transpose(-1, -2));
}

CtrGcnImpl::CtrGcnImpl(const ArchSpec& spec, int num_class, int num_point,
                       const std::vector<float>& graph)
    : NetworkImpl(spec, num_class, num_point) {
  if (spec.IsGru()) throw std::invalid_argument("CtrGcn: " + spec.arch + " is not a CTR-GCN shape");
  if (const std::string why = spec.Check(); !why.empty())
    throw std::invalid_argument("classifier arch " + spec.arch + ": " + why);
  if (graph.size() != static_cast<size_t>(3) * num_point * num_point)
    throw std::invalid_argument("classifier graph: expected 3 x V x V values");
  const torch::Tensor a =
      torch::from_blob(const_cast<float*>(graph.data()), {3, num_point, num_point}, torch::kFloat32)
          .clone();
  data_bn_ = register_module("data_bn", nn::BatchNorm1d(spec.num_person * spec.in_channels * num_point));
  int in = spec.in_channels;
  for (size_t i = 0; i < spec.channels.size(); ++i) {
    auto unit = TcnGcnUnit(in, spec.channels[i], a, spec.strides[i], /*residual=*/i != 0);
    units_.push_back(register_module("l" + std::to_string(i + 1), unit.ptr()));
    in = spec.channels[i];
  }
  fc_ = register_module("fc", nn::Linear(in, num_class));
  if (spec.dropout > 0) drop_ = register_module("drop_out", nn::Dropout(spec.dropout));
}

Output CtrGcnImpl::Forward(const torch::Tensor& input) {
  const int64_t n = input.size(0), c = input.size(1), t = input.size(2), v = input.size(3),
                m = input.size(4);
  torch::Tensor x = input.permute({0, 4, 3, 1, 2}).contiguous().view({n, m * v * c, t});
  x = data_bn_(x);
  x = x.view({n, m, v, c, t}).permute({0, 1, 3, 4, 2}).contiguous().view({n * m, c, t, v});
  for (auto& u : units_) x = std::static_pointer_cast<TcnGcnUnitImpl>(u)->forward(x);
  const int64_t c_new = x.size(1);
  torch::Tensor features = x.view({n, m, c_new, -1}).mean(3).mean(1);
  torch::Tensor f = drop_ ? drop_(features) : features;
  return {fc_(f), features};
}

int64_t CtrGcnImpl::MacsPerSample() const {
  // Counted from the shapes: every convolution and the CTRGC products.
  int64_t macs = 0;
  const int64_t m = spec_.num_person, v = num_point_;
  int64_t t = spec_.window;
  int in = spec_.in_channels;
  for (size_t i = 0; i < spec_.channels.size(); ++i) {
    const int64_t out = spec_.channels[i];
    const int64_t rel = (in == 3 || in == 9) ? 8 : in / 8;
    // gcn: per subset conv1/conv2 on the time mean, conv3, conv4 on (V, V), product.
    macs += 3 * (2 * in * rel * v + in * out * t * v + rel * out * v * v + out * t * v * v);
    if (in != out) macs += in * out * t * v;
    const int64_t t_out = (t + spec_.strides[i] - 1) / spec_.strides[i];
    const int64_t bc = out / 4;
    // tcn: 4 branch 1x1 convs, two 5x1 temporal convs, the strided 1x1 conv.
    macs += 3 * out * bc * t * v + 2 * bc * bc * 5 * t_out * v + out * bc * t_out * v;
    if (i != 0 && !(in == out && spec_.strides[i] == 1)) macs += in * out * t_out * v;
    t = t_out;
    in = static_cast<int>(out);
  }
  macs *= m;
  macs += static_cast<int64_t>(in) * num_class_;
  return macs;
}

void SetFastEval(bool enabled) { g_fast_eval = enabled; }
bool FastEvalEnabled() { return g_fast_eval; }

void InitLikeReference(CtrGcnImpl& model) {
  torch::NoGradGuard no_grad;
  for (auto& item : model.named_modules("", /*include_self=*/false)) {
    const std::string& name = item.key();
    auto& mod = item.value();
    const bool in_tcn = name.find(".tcn1.") != std::string::npos;
    if (auto* conv = mod->as<nn::Conv2dImpl>()) {
      nn::init::kaiming_normal_(conv->weight, 0.0, torch::kFanOut);
      if (conv->bias.defined()) nn::init::zeros_(conv->bias);
    } else if (auto* bn2 = mod->as<nn::BatchNorm2dImpl>()) {
      // MultiScale_TemporalConv applies weights_init: BN weight ~ N(1, 0.02).
      if (in_tcn)
        bn2->weight.normal_(1.0, 0.02);
      else
        nn::init::ones_(bn2->weight);
      nn::init::zeros_(bn2->bias);
    }
  }
  // unit_gcn's own bn starts at 1e-6 (bn_init(self.bn, 1e-6)).
  for (auto& item : model.named_modules("", false)) {
    const std::string& name = item.key();
    const std::string suffix = ".gcn1.bn";
    if (name.size() >= suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      auto* bn = item.value()->as<nn::BatchNorm2dImpl>();
      nn::init::constant_(bn->weight, 1e-6);
      nn::init::zeros_(bn->bias);
    }
  }
  for (auto& item : model.named_modules("", false)) {
    if (item.key() == "fc") {
      auto* fc = item.value()->as<nn::LinearImpl>();
      fc->weight.normal_(0.0, std::sqrt(2.0 / model.num_class()));
    } else if (item.key() == "data_bn") {
      auto* bn = item.value()->as<nn::BatchNorm1dImpl>();
      nn::init::ones_(bn->weight);
      nn::init::zeros_(bn->bias);
    }
  }
}

std::vector<std::pair<std::string, torch::Tensor>> NamedState(torch::nn::Module& module) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  // The reference's state_dict order: per module, its parameters then its
  // buffers, modules in registration order. libtorch's named_parameters()
  // and named_buffers() each walk that order; interleave them per module.
  for (auto& item : module.named_modules("", /*include_self=*/true)) {
    const std::string prefix = item.key().empty() ? "" : item.key() + ".";
    for (auto& p : item.value()->named_parameters(/*recurse=*/false)) out.emplace_back(prefix + p.key(), p.value());
    for (auto& b : item.value()->named_buffers(/*recurse=*/false)) out.emplace_back(prefix + b.key(), b.value());
  }
  return out;
}

}  // namespace dsag::classifier
