#include "model/dsag_net.h"

#include <cmath>
#include <stdexcept>

namespace dsag::model {
namespace {

namespace F = torch::nn::functional;

torch::Tensor Swish(const torch::Tensor& x) { return x * torch::sigmoid(x); }

// Joint indices as an int64 tensor for index_select.
torch::Tensor IndexTensor(const std::vector<int>& v) {
  return torch::tensor(std::vector<int64_t>(v.begin(), v.end()), torch::TensorOptions().dtype(torch::kInt64));
}

// The release's BasicBlock / BasicBlockTranspose: conv1, bn1, conv2, bn2 and
// a shortcut (conv, bn). BasicBlock's forward never calls bn1 and bn2 (they
// stay in the state_dict, untouched); the transposed block does.
class BasicBlockImpl : public torch::nn::Module {
 public:
  BasicBlockImpl(int64_t in, int64_t out, std::vector<int64_t> k, bool transpose)
      : transpose_(transpose) {
    if (transpose) {
      tconv1_ = register_module("conv1", torch::nn::ConvTranspose2d(
                                             torch::nn::ConvTranspose2dOptions(in, out, k)));
      bn1_ = register_module("bn1", torch::nn::BatchNorm2d(out));
      tconv2_ = register_module("conv2", torch::nn::ConvTranspose2d(
                                             torch::nn::ConvTranspose2dOptions(out, out, 1)));
      bn2_ = register_module("bn2", torch::nn::BatchNorm2d(out));
      shortcut_ = register_module("shortcut", torch::nn::Sequential());
      shortcut_->push_back("conv", torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(in, out, k)));
    } else {
      conv1_ = register_module("conv1", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, k)));
      bn1_ = register_module("bn1", torch::nn::BatchNorm2d(out));
      conv2_ = register_module("conv2", torch::nn::Conv2d(torch::nn::Conv2dOptions(out, out, 1)));
      bn2_ = register_module("bn2", torch::nn::BatchNorm2d(out));
      shortcut_ = register_module("shortcut", torch::nn::Sequential());
      shortcut_->push_back("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, k)));
    }
    shortcut_->push_back("bn", torch::nn::BatchNorm2d(out));
  }

  torch::Tensor forward(const torch::Tensor& x) {
    torch::Tensor y;
    if (transpose_) {
      y = Swish(bn1_(tconv1_(x)));
      y = Swish(bn2_(tconv2_(y)));
    } else {
      y = Swish(conv1_(x));
      y = Swish(conv2_(y));
    }
    return Swish(y + shortcut_->forward(x));
  }

 private:
  bool transpose_;
  torch::nn::Conv2d conv1_{nullptr}, conv2_{nullptr};
  torch::nn::ConvTranspose2d tconv1_{nullptr}, tconv2_{nullptr};
  torch::nn::BatchNorm2d bn1_{nullptr}, bn2_{nullptr};
  torch::nn::Sequential shortcut_{nullptr};
};
TORCH_MODULE(BasicBlock);

// The release's Self_Attn_Seq: causal multi-head self-attention over time,
// output gamma · linear2(attention) + input, gamma initialised 0. layer_norm
// is registered and never called.
class SelfAttentionImpl : public torch::nn::Module {
 public:
  SelfAttentionImpl(int64_t dim, int64_t heads) : heads_(heads), hidden_(dim / heads) {
    if (hidden_ < 1) throw std::invalid_argument("attention width below the number of heads");
    gamma_ = register_parameter("gamma", torch::zeros({1}));
    const double std = std::sqrt(2.0 / static_cast<double>(dim + hidden_));
    w_q_ = register_module("w_q", torch::nn::Linear(dim, heads * hidden_));
    w_k_ = register_module("w_k", torch::nn::Linear(dim, heads * hidden_));
    w_v_ = register_module("w_v", torch::nn::Linear(dim, heads * hidden_));
    {
      torch::NoGradGuard no_grad;
      for (auto* l : {&w_q_, &w_k_, &w_v_}) (*l)->weight.normal_(0, std);
    }
    linear2_ = register_module("linear2", torch::nn::Linear(heads * hidden_, dim));
    layer_norm_ = register_module("layer_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
    temperature_ = std::sqrt(static_cast<double>(hidden_));
  }

  torch::Tensor forward(const torch::Tensor& x) {
    const int64_t bs = x.size(0), len = x.size(1), H = heads_, h = hidden_;
    const auto split = [&](const torch::Tensor& t) {
      return t.view({bs, len, H, h}).permute({2, 0, 1, 3}).contiguous().view({-1, len, h});
    };
    const torch::Tensor q = split(w_q_(x)), k = split(w_k_(x)), v = split(w_v_(x));
    const torch::Tensor mask =
        torch::triu(torch::ones({len, len}, x.options().dtype(torch::kBool)), 1);
    torch::Tensor attn = torch::bmm(q, k.transpose(1, 2)) / temperature_;
    attn = torch::softmax(attn.masked_fill(mask, -std::numeric_limits<float>::infinity()), 2);
    torch::Tensor out = torch::bmm(attn, v).view({H, bs, len, h}).permute({1, 2, 0, 3}).contiguous().view({bs, len, -1});
    return gamma_ * linear2_(out) + x;
  }

 private:
  int64_t heads_, hidden_;
  double temperature_ = 1;
  torch::Tensor gamma_;
  torch::nn::Linear w_q_{nullptr}, w_k_{nullptr}, w_v_{nullptr}, linear2_{nullptr};
  torch::nn::LayerNorm layer_norm_{nullptr};
};
TORCH_MODULE(SelfAttention);

}  // namespace

// One stream's modules, under the release's names.
struct DsagNetImpl::Stream {
  BasicBlock enc1{nullptr}, s1{nullptr}, ta{nullptr}, tb{nullptr}, enc2{nullptr}, s2{nullptr},
      tc{nullptr}, td{nullptr};
  std::shared_ptr<torch::nn::Module> attn1, attn2, dattn1, dattn2;
  BasicBlock dta{nullptr}, dtb{nullptr}, ds1{nullptr}, dconv1{nullptr}, dtc{nullptr}, dtd{nullptr},
      ds2{nullptr}, dconv2{nullptr};
  torch::nn::Linear dlin1{nullptr}, dlin2{nullptr};
  int rows = 0;
};

DsagNetImpl::DsagNetImpl(const DsagConfig& config, const DsagShape& shape)
    : config_(config), shape_(shape) {
  if (const std::string why = config.Check(); !why.empty()) throw std::invalid_argument(why);
  const int T = shape.frames, P = shape.actors, d = T / 16, C = shape.classes;
  if (shape.body_joints * P < 8 || (shape.hand_joints > 0 && shape.hand_joints * P < 8))
    throw std::invalid_argument("each stream needs at least 8 joint rows (actors x joints)");
  body_ = std::make_shared<Stream>();
  body_->rows = P * shape.body_joints;
  if (shape.hand_joints > 0) {
    hand_ = std::make_shared<Stream>();
    hand_->rows = P * shape.hand_joints;
  }
  const auto block = [&](const std::string& name, int64_t in, int64_t out, std::vector<int64_t> k,
                         bool transpose = false) {
    return register_module(name, BasicBlock(in, out, std::move(k), transpose));
  };
  const auto attention = [&](const std::string& name, int64_t dim) -> std::shared_ptr<torch::nn::Module> {
    if (!config.attention) return nullptr;
    return register_module(name, SelfAttention(dim, shape.heads));
  };
  Stream& b = *body_;
  const int Rb = b.rows, Rh = hand_ ? hand_->rows : 0;
  // Registration order is the release's (it fixes the state_dict's order).
  const bool two = config.st_blocks == 2;
  b.enc1 = block("encoder1", 1, 1, {3, 3});
  if (two) b.enc2 = block("encoder2", 1, 1, {3, 3});
  if (hand_) {
    hand_->enc1 = block("encoder1_hand", 1, 1, {3, 3});
    if (two) hand_->enc2 = block("encoder2_hand", 1, 1, {3, 3});
  }
  // Registered by the release, never called: 24 joints x 6.
  if (config.attention) register_module("encoder_attn0", SelfAttention(144, shape.heads));
  // Shapes under the ablation switches (docs/MODEL.md); the defaults are the
  // release's. sf: spatial before temporal inside a level; after: the
  // encoder's attention after each level (the decoder's before each).
  const bool sf = config.st_order == "spatial_first", after = config.attention_position == "after";
  // Encoder attention widths: at level outputs (rows-2)·4 and (rows-4)·2, or
  // at level inputs rows·6 and (rows-2)·4.
  const auto enc_attn = [&](int rows, int level) { return after ? (level == 1 ? (rows - 2) * 4 : (rows - 4) * 2)
                                                                : (level == 1 ? rows * 6 : (rows - 2) * 4); };
  b.attn1 = attention("encoder_attn1", enc_attn(Rb, 1));
  if (two) b.attn2 = attention("encoder_attn2", enc_attn(Rb, 2));
  if (hand_) {
    hand_->attn1 = attention("encoder_attn1_hand", enc_attn(Rh, 1));
    if (two) hand_->attn2 = attention("encoder_attn2_hand", enc_attn(Rh, 2));
  }
  // Time mixers: two levels T-2 -> T/2 -> T/4, T/4-2 -> T/8 -> T/16; one
  // level T-2 -> T/4 -> T/16.
  const int ta_out = two ? T / 2 : T / 4, tb_out = two ? T / 4 : T / 16;
  const auto ts_rows = [&](int rows, int level) { return sf ? rows - 2 * level : rows - 2 * (level - 1); };
  b.ta = block("encode_t", T - 2, ta_out, {1, 1});
  b.tb = block("encode_t0", ta_out, tb_out, {1, 1});
  if (two) {
    b.tc = block("encode_t1", T / 4 - 2, T / 8, {1, 1});
    b.td = block("encode_t2", T / 8, T / 16, {1, 1});
  }
  b.s1 = block("encode_s1", ts_rows(Rb, 1), ts_rows(Rb, 1), {3, 1});
  if (two) b.s2 = block("encode_s2", ts_rows(Rb, 2), ts_rows(Rb, 2), {3, 1});
  if (hand_) {
    Stream& h = *hand_;
    h.ta = block("encode_t1_hand", T - 2, ta_out, {1, 1});
    h.tb = block("encode_t2_hand", ta_out, tb_out, {1, 1});
    if (two) {
      h.tc = block("encode_t1_hand1", T / 4 - 2, T / 8, {1, 1});
      h.td = block("encode_t2_hand1", T / 8, T / 16, {1, 1});
    }
    h.s1 = block("encode_hand_s1", ts_rows(Rh, 1), ts_rows(Rh, 1), {3, 1});
    if (two) h.s2 = block("encode_hand_s2", ts_rows(Rh, 2), ts_rows(Rh, 2), {3, 1});
  }
  // Decoder: level 1 (two levels only) d -> T/4 steps, rows R-4 -> R-2;
  // the last level T/4 (one level: d) -> T steps, rows R-2 -> R.
  if (two) b.dconv1 = block("conv1", 1, 1, {1, 1});
  b.dconv2 = block("conv2", 1, 1, {1, 1});
  if (hand_) {
    if (two) hand_->dconv1 = block("conv3", 1, 1, {1, 1});
    hand_->dconv2 = block("conv4", 1, 1, {1, 1});
  }
  const int tc_in = two ? T / 4 : d, tc_out = two ? T / 2 : T / 4;
  if (two) {
    b.dta = block("decode_t", d, T / 8, {1, 1});
    b.dtb = block("decode_t1", T / 8, T / 4 - 2, {1, 1});
  }
  b.dtc = block("decode_t2", tc_in, tc_out, {1, 1});
  b.dtd = block("decode_t3", tc_out, T - 2, {1, 1});
  if (hand_) {
    Stream& h = *hand_;
    if (two) {
      h.dta = block("decode_t_hand", d, T / 8, {1, 1});
      h.dtb = block("decode_t1_hand", T / 8, T / 4 - 2, {1, 1});
    }
    h.dtc = block("decode_t_hand1", tc_in, tc_out, {1, 1});
    h.dtd = block("decode_t1_hand1", tc_out, T - 2, {1, 1});
  }
  // Decoder attention: at level inputs ·2 and ·4 (the release), or
  // at level outputs ·4 and R·6; one level: its input ·4 or output R·6.
  const auto dec_attn = [&](int rows, int level) {
    if (!two) return after ? (rows - 2) * 4 : rows * 6;
    return after ? (level == 1 ? (rows - 4) * 2 : (rows - 2) * 4) : (level == 1 ? (rows - 2) * 4 : rows * 6);
  };
  if (two) b.dattn1 = attention("decoder_attn1", dec_attn(Rb, 1));
  b.dattn2 = attention("decoder_attn2", dec_attn(Rb, 2));
  if (hand_) {
    if (two) hand_->dattn1 = attention("decoder_attn1_hand", dec_attn(Rh, 1));
    hand_->dattn2 = attention("decoder_attn2_hand", dec_attn(Rh, 2));
  }
  if (two) b.dlin1 = register_module("decoder", torch::nn::Linear((Rb - 4) * 2, (Rb - 2) * 4));
  b.dlin2 = register_module("decoder1", torch::nn::Linear((Rb - 2) * 4, Rb * 6));
  if (hand_) {
    if (two) hand_->dlin1 = register_module("decoder_hand", torch::nn::Linear((Rh - 4) * 2, (Rh - 2) * 4));
    hand_->dlin2 = register_module("decoder_hand1", torch::nn::Linear((Rh - 2) * 4, Rh * 6));
  }
  // Transposed temporal convolutions: over the level's input rows (temporal
  // before spatial, the release) or its output rows (the mirrored order).
  const auto ds_rows = [&](int rows, int level) { return sf ? rows - 4 + 2 * (level - 1) : rows - 2 + 2 * (level - 1); };
  if (two) b.ds1 = block("decode_s1", ds_rows(Rb, 1), ds_rows(Rb, 1), {3, 1}, true);
  b.ds2 = block("decode_s2", ds_rows(Rb, 2), ds_rows(Rb, 2), {3, 1}, true);
  if (hand_) {
    if (two) hand_->ds1 = block("decode_s1_hand", ds_rows(Rh, 1), ds_rows(Rh, 1), {3, 1}, true);
    hand_->ds2 = block("decode_s2_hand", ds_rows(Rh, 2), ds_rows(Rh, 2), {3, 1}, true);
  }
  const auto conv1d = [&](const std::string& name, int64_t in, int64_t out) {
    return register_module(name, torch::nn::Conv1d(torch::nn::Conv1dOptions(in, out, 1)));
  };
  const int Eb = shape.body_feature, E = shape.feature(), Z = shape.latent;
  if (config.trajectory) {
    for (int k = 0; k < 4; ++k) root_dec_.push_back(conv1d("root" + std::to_string(k + 1), d << k, d << (k + 1)));
    root5_ = register_module("root5", torch::nn::Linear(Eb / d, 3 * P));
    for (int k = 0; k < 4; ++k)
      root_enc_.push_back(conv1d("r_encoder" + std::to_string(k), T >> k, T >> (k + 1)));
    r_encoder4_ = register_module("r_encoder4", torch::nn::Linear(d * 3 * P, 20));
  }
  for (int k = 0; k < 4; ++k)
    seq_enc_.push_back(conv1d("seq_encoder" + std::to_string(k), T >> k, T >> (k + 1)));
  seq_encoder4_ = register_module("seq_encoder4", torch::nn::Linear(d, 4));
  seq_decoder1_ = register_module("seq_decoder1", torch::nn::Linear(E, d));
  for (int k = 0; k < 4; ++k)
    seq_dec_.push_back(conv1d("seq_decoder" + std::to_string(k + 2), d << k, d << (k + 1)));
  if (config.wrist_encoder) {
    for (int k = 0; k < 4; ++k)
      wrist_enc_.push_back(conv1d("wrist_encoder" + std::to_string(k), T >> k, T >> (k + 1)));
    wrist_encoder4_ = register_module("wrist_encoder4", torch::nn::Linear(d * 6 * P, 10));
  }
  const int side = (config.trajectory ? 20 : 0) + (config.wrist_encoder ? 10 : 0) + 4;
  hidden2latent_ = register_module("hidden2latent", torch::nn::Linear(E + side + C + 6, 2 * Z));
  latent2hidden_ = register_module("latent2hidden", torch::nn::Linear(Z + C + 6, E));
  if (shape.components > 0) {
    const int K = shape.components;
    z_pre_ = register_parameter("z_pre", torch::randn({1, 2 * K, Z}) / std::sqrt(static_cast<double>(K) * Z));
    pi_ = register_parameter("pi", torch::ones({K}) / K, /*requires_grad=*/false);
  }
}

torch::Tensor DsagNetImpl::Attend(const std::shared_ptr<torch::nn::Module>& a, const torch::Tensor& x) {
  if (!a) return x;
  return static_cast<SelfAttentionImpl&>(*a).forward(x);
}

torch::Tensor DsagNetImpl::Encode(Stream& s, const torch::Tensor& input, int R) {
  const int64_t N = input.size(0), T = shape_.frames;
  const bool sf = config_.st_order == "spatial_first", after = config_.attention_position == "after";
  // One ST level over `steps` steps of r x w values: a 3x3 convolution over
  // (rows, 6D columns) and a 3-step convolution over time (either order),
  // the time mixers, the attention after (or before) it.
  const auto level = [&](torch::Tensor x, BasicBlock& spatial, BasicBlock& temporal, BasicBlock& t1,
                         BasicBlock& t2, const std::shared_ptr<torch::nn::Module>& attn, int64_t steps,
                         int64_t r, int64_t w) {
    if (!after) x = Attend(attn, x.reshape({N, steps, r * w}));
    if (sf) {
      x = spatial(x.reshape({N * steps, 1, r, w}));
      x = temporal(x.reshape({N, steps, r - 2, w - 2}).transpose(2, 1)).transpose(2, 1);
    } else {
      x = temporal(x.reshape({N, steps, r, w}).transpose(2, 1)).transpose(2, 1);
      x = spatial(x.reshape({N * (steps - 2), 1, r, w})).reshape({N, steps - 2, r - 2, w - 2});
    }
    x = t2(t1(x));
    if (after) x = Attend(attn, x.reshape({N, x.size(1), -1}));
    return x;
  };
  torch::Tensor x = level(input, s.enc1, s.s1, s.ta, s.tb, s.attn1, T, R, 6);
  if (config_.st_blocks == 2) x = level(x, s.enc2, s.s2, s.tc, s.td, s.attn2, T / 4, R - 2, 4);
  return x.reshape({N, -1});
}

torch::Tensor DsagNetImpl::DecodeStream(Stream& s, const torch::Tensor& z, int R) {
  const int64_t N = z.size(0), T = shape_.frames, d = T / 16;
  const bool sf = config_.st_order == "spatial_first", after = config_.attention_position == "after";
  // One level from `steps` steps of r x w values to `out_steps` of
  // (r+2) x (w+2): the time mixers, a transposed 3-step convolution over
  // time, a 1x1 convolution and the linear layer over joints (in the order
  // that mirrors the encoder's), the attention before (or after) it.
  const auto level = [&](torch::Tensor x, BasicBlock& u1, BasicBlock& u2, BasicBlock& temporal, BasicBlock& conv,
                         torch::nn::Linear& lin, const std::shared_ptr<torch::nn::Module>& attn, int64_t steps,
                         int64_t out_steps, int64_t r, int64_t w) {
    if (after) x = Attend(attn, x.reshape({N, steps, r * w}));
    x = u2(u1(x.reshape({N, steps, r, w})));
    if (sf) {
      x = temporal(x.transpose(2, 1)).transpose(2, 1);
      x = conv(x.reshape({N * out_steps, 1, r, w})).reshape({N, out_steps, -1});
      x = lin(x);
    } else {
      x = lin(x.reshape({N, out_steps - 2, r * w}));
      x = temporal(x.reshape({N, out_steps - 2, r + 2, w + 2}).transpose(2, 1)).transpose(2, 1);
      x = conv(x.reshape({N * out_steps, 1, r + 2, w + 2})).reshape({N, out_steps, -1});
    }
    if (!after) x = Attend(attn, x);
    return x;
  };
  if (config_.st_blocks == 1)
    return level(z, s.dtc, s.dtd, s.ds2, s.dconv2, s.dlin2, s.dattn2, d, T, R - 2, 4);
  torch::Tensor x = level(z, s.dta, s.dtb, s.ds1, s.dconv1, s.dlin1, s.dattn1, d, T / 4, R - 4, 2);
  return level(x, s.dtc, s.dtd, s.ds2, s.dconv2, s.dlin2, s.dattn2, T / 4, T, R - 2, 4);
}

namespace {

// log N(x; m, v) summed over the last axis.
torch::Tensor LogNormal(const torch::Tensor& x, const torch::Tensor& m, const torch::Tensor& v) {
  const double c = -0.5 * x.size(-1) * std::log(2 * M_PI);
  return c - 0.5 * torch::log(v).sum(-1) - 0.5 * ((x - m).pow(2) / v).sum(-1);
}

std::pair<torch::Tensor, torch::Tensor> GaussianParameters(const torch::Tensor& h, int64_t dim) {
  auto parts = torch::split(h, h.size(dim) / 2, dim);
  return {parts[0], F::softplus(parts[1]) + 1e-8};
}

}  // namespace

DsagOutput DsagNetImpl::Forward(const DsagInput& in) {
  const int64_t N = in.body.size(0);
  std::vector<torch::Tensor> parts = {Encode(*body_, in.body, body_->rows)};
  if (hand_) parts.push_back(Encode(*hand_, in.hand, hand_->rows));
  if (config_.trajectory) {
    torch::Tensor r = in.root;
    for (auto& c : root_enc_) r = Swish(c(r));
    parts.push_back(r_encoder4_(r.reshape({N, -1})));
  }
  if (config_.wrist_encoder) {
    torch::Tensor w = in.wrist;
    for (auto& c : wrist_enc_) w = Swish(c(w));
    parts.push_back(wrist_encoder4_(w.reshape({N, -1})));
  }
  {
    torch::Tensor q = in.duration;
    for (auto& c : seq_enc_) q = torch::relu(c(q));
    parts.push_back(torch::relu(seq_encoder4_(q.reshape({N, -1}))));
  }
  parts.push_back(in.viewpoint);
  parts.push_back(in.label);
  auto [mean, var] = GaussianParameters(hidden2latent_(torch::cat(parts, 1)), 1);
  const torch::Tensor noise = in.noise.defined() ? in.noise : torch::randn(mean.sizes(), mean.options());
  const torch::Tensor z = mean + var.sqrt() * noise;
  const torch::Tensor log_q = LogNormal(z, mean, var);
  torch::Tensor log_p;
  if (shape_.components > 0) {
    auto [m, v] = GaussianParameters(z_pre_, 1);  // (1, K, Z)
    const torch::Tensor lp = LogNormal(z.unsqueeze(1), m, v);  // (N, K)
    if (config_.component_choice == "class") {
      // The paper's class-conditional prior: a sequence of class c is held
      // to component c mod K, the one generation samples for c.
      const torch::Tensor k = in.label.argmax(1).remainder(shape_.components);
      log_p = lp.gather(1, k.unsqueeze(1)).squeeze(1);
    } else {
      // log-mean-exp over the components, as the release (max + log sum exp).
      const torch::Tensor mx = std::get<0>(lp.max(1));
      log_p = mx + (lp - mx.unsqueeze(1)).exp().sum(1).log() - std::log(static_cast<double>(shape_.components));
    }
  } else {
    log_p = LogNormal(z, torch::zeros_like(z), torch::ones_like(z));
  }
  DsagOutput out = Decode(z, in.label, in.viewpoint);
  out.kl = (log_q - log_p).mean();
  out.mean = mean;
  out.var = var;
  return out;
}

DsagOutput DsagNetImpl::Decode(const torch::Tensor& z, const torch::Tensor& label,
                               const torch::Tensor& viewpoint) {
  const int64_t N = z.size(0), T = shape_.frames, P = shape_.actors, d = T / 16;
  const torch::Tensor h = latent2hidden_(torch::cat({z, viewpoint, label}, 1));
  DsagOutput out;
  {
    torch::Tensor q = seq_decoder1_(h);
    q = (config_.duration_hidden == "leaky" ? F::leaky_relu(q, F::LeakyReLUFuncOptions().negative_slope(0.01))
                                            : torch::relu(q))
            .unsqueeze(-1);
    for (size_t k = 0; k < seq_dec_.size(); ++k) {
      q = seq_dec_[k](q);
      if (k + 1 < seq_dec_.size()) q = torch::relu(q);
    }
    if (config_.duration == "sigmoid") {
      out.duration = torch::sigmoid(q);
    } else {
      // Monotone: the first value, then positive increments, summed.
      const torch::Tensor inc = torch::cat({q.narrow(1, 0, 1), F::softplus(q.narrow(1, 1, T - 1))}, 1);
      out.duration = torch::sigmoid(inc.cumsum(1));
    }
  }
  const int64_t Eb = shape_.body_feature;
  const torch::Tensor zb = h.narrow(1, 0, Eb);
  if (config_.trajectory) {
    torch::Tensor r = zb.reshape({N, d, -1});
    for (auto& c : root_dec_) r = Swish(c(r));
    out.root = root5_(r);
  }
  out.body = DecodeStream(*body_, zb, body_->rows).reshape({N, T, P, shape_.body_joints, 6});
  if (hand_)
    out.hand = DecodeStream(*hand_, h.narrow(1, Eb, shape_.hand_feature), hand_->rows)
                   .reshape({N, T, P, shape_.hand_joints, 6});
  return out;
}

torch::Tensor DsagNetImpl::SamplePrior(const torch::Tensor& labels) {
  const int64_t N = labels.size(0), Z = shape_.latent;
  if (shape_.components == 0) return torch::randn({N, Z});
  auto [m, v] = GaussianParameters(z_pre_.squeeze(0), 0);  // (K, Z)
  const int64_t K = shape_.components;
  const torch::Tensor k = config_.component_choice == "class"
                              ? labels.remainder(K)
                              : torch::randint(K, {N}, torch::TensorOptions().dtype(torch::kInt64));
  const torch::Tensor mk = m.index_select(0, k), vk = v.index_select(0, k);
  return mk + vk.sqrt() * torch::randn({N, Z});
}

int64_t DsagNetImpl::NumParameters() const {
  int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

torch::Tensor SixdToMatrices(const torch::Tensor& sixd) {
  const auto lead = sixd.sizes().slice(0, sixd.dim() - 1).vec();
  const torch::Tensor x = sixd.reshape({-1, 3, 2});
  const torch::Tensor a1 = x.select(2, 0), a2 = x.select(2, 1);
  const auto opt = F::NormalizeFuncOptions().dim(1).eps(1e-6);
  const torch::Tensor b1 = F::normalize(a1, opt);
  const torch::Tensor b2 = F::normalize(a2 - (b1 * a2).sum(1, true) * b1, opt);
  const torch::Tensor b3 = torch::cross(b1, b2, 1);
  std::vector<int64_t> shape = lead;
  shape.push_back(3);
  shape.push_back(3);
  return torch::stack({b1, b2, b3}, -1).reshape(shape);
}

torch::Tensor ForwardKinematics(const torch::Tensor& R, const torch::Tensor& offsets,
                                const std::vector<int>& parents) {
  // Joints of one depth in the tree at once: each level is one batched
  // product with its parents' (the previous level's) transforms, so an
  // SMPL-H skeleton takes 11 steps instead of 51.
  const int J = static_cast<int>(parents.size());
  std::vector<int> depth(J, 0), slot(J, 0);
  std::vector<std::vector<int64_t>> level_joints, level_parent_slots;
  for (int j = 0; j < J; ++j) {
    depth[j] = j == 0 ? 0 : depth[parents[j]] + 1;
    if (depth[j] >= static_cast<int>(level_joints.size())) {
      level_joints.emplace_back();
      level_parent_slots.emplace_back();
    }
    slot[j] = static_cast<int>(level_joints[depth[j]].size());
    level_joints[depth[j]].push_back(j);
    level_parent_slots[depth[j]].push_back(j == 0 ? 0 : slot[parents[j]]);
  }
  const auto index = [](const std::vector<int64_t>& v) {
    return torch::tensor(v, torch::TensorOptions().dtype(torch::kInt64));
  };
  std::vector<torch::Tensor> G, pos;
  G.push_back(R.narrow(1, 0, 1));
  pos.push_back(offsets.narrow(1, 0, 1));
  for (size_t l = 1; l < level_joints.size(); ++l) {
    const torch::Tensor js = index(level_joints[l]), ps = index(level_parent_slots[l]);
    const torch::Tensor Gp = G[l - 1].index_select(1, ps);
    G.push_back(torch::matmul(Gp, R.index_select(1, js)));
    pos.push_back(pos[l - 1].index_select(1, ps) +
                  torch::matmul(Gp, offsets.index_select(1, js).unsqueeze(-1)).squeeze(-1));
  }
  // Back from level order to joint order.
  std::vector<int64_t> where(J);
  int64_t k = 0;
  for (const auto& lj : level_joints)
    for (int64_t j : lj) where[j] = k++;
  return torch::cat(pos, 1).index_select(1, index(where));
}

torch::Tensor StreamsToSkeleton(const torch::Tensor& body, const torch::Tensor& hand,
                                const std::vector<int>& body_index, const std::vector<int>& hand_index) {
  const int64_t J = static_cast<int64_t>(body_index.size() + hand_index.size());
  std::vector<int64_t> order(J, -1);
  for (size_t k = 0; k < body_index.size(); ++k) order[body_index[k]] = static_cast<int64_t>(k);
  for (size_t k = 0; k < hand_index.size(); ++k)
    order[hand_index[k]] = static_cast<int64_t>(body_index.size() + k);
  const torch::Tensor stream = hand.defined() ? torch::cat({body, hand}, 3) : body;
  return stream.index_select(3, torch::tensor(order, torch::TensorOptions().dtype(torch::kInt64)));
}

torch::Tensor JointsFromRotations(const torch::Tensor& sixd, const torch::Tensor& offsets,
                                  const std::vector<int>& parents) {
  const int64_t B = sixd.size(0), T = sixd.size(1), P = sixd.size(2), J = sixd.size(3);
  const torch::Tensor R = SixdToMatrices(sixd).reshape({B * T * P, J, 3, 3});
  const torch::Tensor off = offsets.unsqueeze(1).expand({B, T, P, J, 3}).reshape({B * T * P, J, 3});
  return ForwardKinematics(R, off, parents).reshape({B, T, P, J, 3});
}

DsagLoss ComputeLoss(const DsagConfig& c, const DsagInput& in, const DsagOutput& out,
                     const DsagTarget& target, const std::vector<int>& parents,
                     const std::vector<int>& body_index, const std::vector<int>& hand_index,
                     const std::vector<int>& leg_joints) {
  const int64_t B = out.body.size(0), T = out.body.size(1);
  const bool hands = out.hand.defined();
  const torch::Tensor m = target.mask.to(torch::kFloat32);  // (B, T)
  // Masked L1 mean over every element of the valid steps.
  const auto masked = [&](const torch::Tensor& a, const torch::Tensor& b) {
    const torch::Tensor diff = (a - b).abs().reshape({B, T, -1});
    const torch::Tensor mm = m.unsqueeze(-1).expand_as(diff);
    return (diff * mm).sum() / (mm.sum() + 1e-7);
  };
  DsagLoss loss;
  torch::Tensor pose = torch::zeros({});
  const torch::Tensor full = StreamsToSkeleton(out.body, out.hand, body_index, hand_index);
  if (c.loss_3d) {
    const torch::Tensor pred = JointsFromRotations(full, target.offsets, parents);
    const torch::Tensor bi = IndexTensor(body_index);
    const torch::Tensor l3d = masked(pred.index_select(3, bi), target.joints.index_select(3, bi));
    loss.terms.emplace_back("3d", l3d);
    pose = pose + l3d;
    if (!hand_index.empty()) {
      const torch::Tensor hi = IndexTensor(hand_index);
      const torch::Tensor l3h = masked(pred.index_select(3, hi), target.joints.index_select(3, hi));
      loss.terms.emplace_back("3d_hand", l3h);
      pose = pose + l3h;
    }
  }
  if (c.loss_rotation) {
    const torch::Tensor body_true = in.body.reshape(out.body.sizes());
    const torch::Tensor l6d = masked(out.body, body_true);
    loss.terms.emplace_back("6d", l6d);
    pose = pose + c.weight_6d * l6d;
    if (!leg_joints.empty()) {
      const torch::Tensor li = IndexTensor(leg_joints);
      const torch::Tensor diff = (out.body.index_select(3, li) - body_true.index_select(3, li)).abs().reshape({B, T, -1});
      const torch::Tensor mm = m.unsqueeze(-1).expand_as(diff);
      const torch::Tensor per = (diff * mm).sum({1, 2}) / (mm.sum({1, 2}) + 1e-7);
      const torch::Tensor leg = (per * target.leg.to(torch::kFloat32)).mean();
      loss.terms.emplace_back("leg", leg);
      pose = pose + c.weight_leg * leg;
    }
    if (hands) {
      const torch::Tensor l6h = masked(out.hand, in.hand.reshape(out.hand.sizes()));
      loss.terms.emplace_back("6d_hand", l6h);
      pose = pose + l6h;
    }
  }
  torch::Tensor total = c.weight_pose * pose;
  if (out.kl.defined()) {
    loss.terms.emplace_back("kl", out.kl);
    total = total + c.weight_kl * out.kl;
  }
  if (c.trajectory && c.loss_trajectory && out.root.defined()) {
    const torch::Tensor lr = masked(out.root, in.root);
    loss.terms.emplace_back("root", lr);
    total = total + c.weight_root * lr;
  }
  if (c.loss_length) {
    const torch::Tensor ll = (out.duration - in.duration).abs().mean();
    loss.terms.emplace_back("length", ll);
    total = total + c.weight_length * ll;
  }
  loss.total = total;
  return loss;
}

torch::Tensor StaticPoseError3d(const DsagInput& in, const DsagTarget& target, const std::vector<int>& parents,
                                const std::vector<int>& body_index, const std::vector<int>& hand_index) {
  torch::NoGradGuard no_grad;
  const torch::Tensor& joints = target.joints;  // (B, T, P, J, 3)
  const int64_t B = joints.size(0), T = joints.size(1), P = joints.size(2);
  const torch::Tensor m = target.mask.to(torch::kFloat32);                      // (B, T)
  const torch::Tensor steps = m.sum(1).clamp_min(1).view({B, 1, 1, 1, 1});
  const auto held = [&](const torch::Tensor& stream, size_t joints_in_stream) {
    const torch::Tensor x = stream.reshape({B, T, P, static_cast<int64_t>(joints_in_stream), 6});
    const torch::Tensor mean = (x * m.view({B, T, 1, 1, 1})).sum(1, /*keepdim=*/true) / steps;
    return mean.expand_as(x);
  };
  const torch::Tensor body = held(in.body, body_index.size());
  const torch::Tensor hand = in.hand.defined() ? held(in.hand, hand_index.size()) : torch::Tensor();
  const torch::Tensor pred = JointsFromRotations(StreamsToSkeleton(body, hand, body_index, hand_index),
                                                 target.offsets, parents);
  const torch::Tensor bi = IndexTensor(body_index);
  const torch::Tensor diff = (pred.index_select(3, bi) - joints.index_select(3, bi)).abs().reshape({B, T, -1});
  const torch::Tensor sum = (diff * m.unsqueeze(-1)).sum({1, 2}).to(torch::kFloat64);
  const torch::Tensor count = (m.sum(1) * static_cast<double>(diff.size(2))).to(torch::kFloat64);
  return torch::stack({sum, count}, 1);
}

}  // namespace dsag::model
