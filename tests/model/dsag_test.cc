// The DSAG generator: shapes and size against the release, parity with the
// PyTorch restatement (tests/model/dsag_reference.py, Debian's
// python3-torch) in both directions, the data representation, training
// (one step, overfitting, ablations, resume) and sampling.
#include <fmt/format.h>
#include <malloc.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <sstream>
#include <string>
#include <thread>

#include <unistd.h>

#include "classifier/checkpoint.h"
#include "classifier/distributed.h"
#include "core/error.h"
#include "formats/config.h"
#include "formats/npy.h"
#include "formats/torch_state_dict.h"
#include "model/builtin_configs.h"
#include "model/dsag_config.h"
#include "model/dsag_data.h"
#include "model/dsag_net.h"
#include "model/dsag_train.h"
#include "model/torch_runtime.h"
#include "tests/cli/tiny_dataset.h"
#include "tests/support/test_files.h"

extern "C" int openblas_get_num_threads();

namespace dsag::model {
namespace {

namespace fs = std::filesystem;

// As dsag-torch does (cli/main.cc): keep libtorch's large blocks in the heap.
[[maybe_unused]] const bool kHeapTuned = [] {
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  return true;
}();

DsagConfig Builtin(const std::string& name, std::string* yaml = nullptr) {
  DsagConfig c;
  formats::ConfigBinder b;
  c.Bind(&b);
  std::string source;
  b.LoadString(GeneratorConfigText(name, &source), source);
  if (yaml) *yaml = b.Dump();
  return c;
}

DsagShape ShapeOf(const DsagConfig& c, int classes) {
  const StreamLayout l = LayoutFor(core::MakeSkeleton(core::Topology::kSmplh52), c);
  return ShapeFor(c, static_cast<int>(l.body.size()), static_cast<int>(l.hand.size()), classes);
}

TEST(DsagNet, PaperConfigIsTheReleaseModel) {
  const DsagConfig c = Builtin("ntu_xpose");
  DsagNet net(c, ShapeOf(c, 120));
  // Counted by running skelemoa/dsag's Model(120, 768) with python3-torch.
  EXPECT_EQ(net->NumParameters(), 3559505);
  const auto state = classifier::NamedState(*net);
  ASSERT_EQ(state.size(), 835u);
  EXPECT_EQ(state[0].first, "z_pre");
  EXPECT_EQ(state[1].first, "pi");
  EXPECT_EQ(state[2].first, "encoder1.conv1.weight");
  EXPECT_EQ(state.back().first, "latent2hidden.bias");
  EXPECT_EQ(ShapeOf(c, 120).feature(), 768);
}

DsagInput RandomInput(const DsagShape& s, int64_t B) {
  DsagInput in;
  const int T = s.frames, P = s.actors;
  in.body = torch::randn({B, T, P * s.body_joints * 6});
  if (s.hand_joints) in.hand = torch::randn({B, T, P * s.hand_joints * 6});
  in.label = torch::zeros({B, s.classes});
  for (int64_t k = 0; k < B; ++k) in.label[k][k % s.classes] = 1;
  in.viewpoint = torch::randn({B, 6});
  in.root = torch::randn({B, T, 3 * P}) * 0.3;
  in.duration = torch::rand({B, T, 1});
  in.wrist = torch::randn({B, T, 6 * P}) * 0.3;
  return in;
}

TEST(DsagNet, OutputShapes) {
  const DsagConfig c = Builtin("tiny");
  const DsagShape s = ShapeOf(c, 5);
  torch::manual_seed(0);
  DsagNet net(c, s);
  const DsagOutput o = net->Forward(RandomInput(s, 3));
  EXPECT_EQ(o.body.sizes(), (std::vector<int64_t>{3, 32, 2, 22, 6}));
  EXPECT_EQ(o.hand.sizes(), (std::vector<int64_t>{3, 32, 2, 30, 6}));
  EXPECT_EQ(o.root.sizes(), (std::vector<int64_t>{3, 32, 6}));
  EXPECT_EQ(o.duration.sizes(), (std::vector<int64_t>{3, 32, 1}));
  EXPECT_EQ(o.kl.dim(), 0);
  // The paper's duration decoder is monotone.
  const torch::Tensor d = o.duration.squeeze(-1);
  EXPECT_TRUE((d.narrow(1, 1, 31) >= d.narrow(1, 0, 31)).all().item<bool>());
  const torch::Tensor z = net->SamplePrior(torch::tensor({0, 4, 2}, torch::kInt64));
  EXPECT_EQ(z.sizes(), (std::vector<int64_t>{3, 64}));
}

bool HaveTorch() {
  return std::system("'" DSAG_PYTHON "' -c 'import torch, numpy' > /dev/null 2>&1") == 0;
}

torch::Tensor Npy(const std::string& path) {
  const formats::NpyArray a = formats::ReadNpy(path);
  std::vector<float> v = a.ToFloat();
  return torch::from_blob(v.data(), a.shape, torch::kFloat32).clone();
}

void ExpectClose(const torch::Tensor& a, const torch::Tensor& b, const std::string& what) {
  ASSERT_EQ(a.sizes(), b.sizes()) << what;
  const double scale = std::max(1.0, b.abs().max().item<double>());
  EXPECT_LE((a - b).abs().max().item<double>() / scale, 1e-4) << what;
}

// Python makes weights, inputs and outputs; dsag loads the weights, must
// give the same outputs and loss, and its exported state must load back
// there unchanged.
void Parity(const std::string& config_name, int classes) {
  if (!HaveTorch()) GTEST_SKIP() << DSAG_PYTHON << " has no torch";
  DsagConfig c = Builtin(config_name);
  if (c.components == 0) c.components = classes;
  c.component_choice = "uniform";  // the release's KL: the mixture over every component
  c.weight_kl = 0.1;               // the release's loss weights (the restatement's)
  c.duration_hidden = "relu";      // the release's duration decoder
  const DsagShape s = ShapeOf(c, classes);
  const core::Skeleton sk = core::MakeSkeleton(core::Topology::kSmplh52);
  testing::TempDir dir;
  formats::WriteFileAtomic(dir.File("parents.json"), nlohmann::json(sk.parents).dump());
  const std::string cmd = fmt::format("'{}' '{}' make '{}' {} {} {} {} {} {} {}", DSAG_PYTHON,
                                      testing::SourcePath("tests/model/dsag_reference.py"), dir.path(),
                                      s.frames, s.actors, s.body_joints, s.hand_joints, s.latent,
                                      s.classes, s.components);
  std::string log;
  ASSERT_EQ(testing::RunShell(cmd, &log), 0) << log;
  DsagNet net(c, s);
  classifier::ImportState(*net, formats::ReadTorchStateDict(dir.File("state.pt")), "state.pt");
  DsagInput in;
  in.body = Npy(dir.File("in_body.npy"));
  in.hand = Npy(dir.File("in_hand.npy"));
  in.label = Npy(dir.File("in_y.npy"));
  in.viewpoint = Npy(dir.File("in_rot.npy"));
  in.root = Npy(dir.File("in_root.npy"));
  in.duration = Npy(dir.File("in_seq.npy"));
  in.wrist = Npy(dir.File("in_wrist.npy"));
  in.noise = Npy(dir.File("in_noise.npy"));
  net->eval();
  {
    torch::NoGradGuard g;
    const DsagOutput o = net->Forward(in);
    ExpectClose(o.body, Npy(dir.File("eval_body.npy")), "eval body");
    ExpectClose(o.hand, Npy(dir.File("eval_hand.npy")), "eval hand");
    ExpectClose(o.root, Npy(dir.File("eval_root.npy")), "eval root");
    ExpectClose(o.duration, Npy(dir.File("eval_duration.npy")), "eval duration");
    ExpectClose(o.mean, Npy(dir.File("eval_mean.npy")), "posterior mean");
    ExpectClose(o.var, Npy(dir.File("eval_var.npy")), "posterior variance");
    ExpectClose(o.kl.reshape({1}), Npy(dir.File("eval_kl.npy")).reshape({1}), "eval kl");
  }
  net->train();
  const DsagOutput o = net->Forward(in);
  ExpectClose(o.body, Npy(dir.File("train_body.npy")), "train body");
  ExpectClose(o.hand, Npy(dir.File("train_hand.npy")), "train hand");
  ExpectClose(o.duration, Npy(dir.File("train_duration.npy")), "train duration");
  DsagTarget t;
  t.offsets = Npy(dir.File("in_offsets.npy"));
  t.mask = Npy(dir.File("in_mask.npy"));
  t.leg = Npy(dir.File("in_leg.npy"));
  const StreamLayout layout = LayoutFor(sk, c);
  {
    torch::NoGradGuard g;
    t.joints = JointsFromRotations(
        StreamsToSkeleton(in.body.reshape(o.body.sizes()), in.hand.reshape(o.hand.sizes()), layout.body, layout.hand),
        t.offsets, sk.parents);
  }
  const DsagLoss loss = ComputeLoss(c, in, o, t, sk.parents, layout.body, layout.hand, layout.legs);
  ExpectClose(loss.total.reshape({1}), Npy(dir.File("train_loss.npy")), "loss");
  // And back: what dsag writes of the weights it read loads there unchanged.
  classifier::ImportState(*net, formats::ReadTorchStateDict(dir.File("state.pt")), "state.pt");
  const auto again = formats::SerializeTorchStateDict(classifier::ExportState(*net));
  formats::WriteFileAtomic(dir.File("state_cpp.pt"), again.data(), again.size());
  ASSERT_EQ(testing::RunShell(fmt::format("'{}' '{}' check '{}'", DSAG_PYTHON,
                                          testing::SourcePath("tests/model/dsag_reference.py"), dir.path()),
                              &log),
            0)
      << log;
  EXPECT_NE(log.find("ok"), std::string::npos) << log;
}

TEST(DsagNet, ParityWithPyTorchPaperConfig) { Parity("ntu_xpose", 120); }
TEST(DsagNet, ParityWithPyTorchTinyConfig) { Parity("tiny", 7); }

TEST(DsagData, Representation) {
  const core::Dataset d = testing::TinyDataset(2, 24);
  DsagConfig c = Builtin("tiny");
  const DsagData x = MakeDsagData(d.sequences, d.skeleton, d.class_source_ids, c, "tiny");
  ASSERT_EQ(x.n, 6);
  // 24 frames at stride 4: 6 steps; 25 frames: 7.
  ASSERT_EQ(c.stride, 4);
  EXPECT_EQ(x.length[0], 6);
  EXPECT_EQ(x.length[1], 7);
  const int T = c.frames, P = 2, Jb = 22;
  // A one-actor sequence fills slot 2 with actor 1.
  const float* b = x.body.data();
  EXPECT_EQ(0, std::memcmp(b, b + Jb * 6, Jb * 6 * sizeof(float)));
  // Steps past the length repeat the last one.
  const size_t step = static_cast<size_t>(P) * Jb * 6;
  EXPECT_EQ(0, std::memcmp(b + 5 * step, b + 20 * step, step * sizeof(float)));
  EXPECT_NE(0, std::memcmp(b + 4 * step, b + 5 * step, step * sizeof(float)));
  // Trajectory: actor 1 starts at the origin; a duplicated actor 2 is at 0.
  EXPECT_EQ(x.root[0], 0.f);
  EXPECT_EQ(x.root[3], 0.f);
  // Duration curve: t / L, 1 from L on and at the last step.
  EXPECT_FLOAT_EQ(x.duration[3], 3.0f / 6);
  EXPECT_FLOAT_EQ(x.duration[6], 1.0f);
  EXPECT_FLOAT_EQ(x.duration[T - 1], 1.0f);
  EXPECT_EQ(LengthFromCurve(x.duration.data(), T, c.duration_threshold), 6);
  // Class 3 (two actors): slot 2's trajectory is its root minus actor 1's.
  const size_t i = 4;
  EXPECT_EQ(x.num_actors[i], 2);
  const auto& q = d.sequences[i];
  for (int k = 0; k < 3; ++k)
    EXPECT_FLOAT_EQ(x.root[i * T * 3 * P + 3 + k], q.actors[1].root[k] - q.actors[0].root[k]);
  EXPECT_NE(x.root[i * T * 3 * P + 3], 0.f);
  EXPECT_EQ(x.layout.legs, (std::vector<int>{1, 2, 4, 5, 7, 8, 10, 11}));
}

struct Fixture {
  core::Dataset data = testing::TinyDataset(4, 24);
  DsagConfig config;
  DsagShape shape;
  DsagData x;
  explicit Fixture(DsagConfig c) : config(std::move(c)) {
    x = MakeDsagData(data.sequences, data.skeleton, data.class_source_ids, config, "tiny");
    const StreamLayout& l = x.layout;
    shape = ShapeFor(config, static_cast<int>(l.body.size()), static_cast<int>(l.hand.size()), 3);
  }
};

// A fixed batch of every sequence, with its targets, the posterior's noise 0.
std::pair<DsagInput, DsagTarget> FixedBatch(const Fixture& f) {
  std::vector<int64_t> items(f.x.n);
  for (int64_t k = 0; k < f.x.n; ++k) items[k] = k;
  TrainingBatch b = MakeTrainingBatch(f.x, items, 3, f.data.skeleton.parents);
  b.in.noise = torch::zeros({f.x.n, f.shape.latent});
  return {b.in, b.target};
}

double Step(DsagNet& net, torch::optim::Optimizer& opt, const Fixture& f, const DsagInput& in,
            const DsagTarget& t, double* joints_3d = nullptr) {
  opt.zero_grad();
  const DsagOutput o = net->Forward(in);
  const DsagLoss l = ComputeLoss(f.config, in, o, t, f.data.skeleton.parents, f.x.layout.body,
                                 f.x.layout.hand, f.x.layout.legs);
  l.total.backward();
  opt.step();
  if (joints_3d) *joints_3d = l.terms.at(0).second.item<double>();
  return l.total.item<double>();
}

TEST(DsagTrain, TheStaticPoseErrorIsTheLossOfTheHeldMeanPose) {
  Fixture f(Builtin("tiny"));
  auto [in, t] = FixedBatch(f);
  const int64_t B = f.x.n, T = f.config.frames, P = f.config.actors;
  const auto& L = f.x.layout;
  const torch::Tensor e = StaticPoseError3d(in, t, f.data.skeleton.parents, L.body, L.hand);
  ASSERT_EQ(e.sizes(), torch::IntArrayRef({B, 2}));
  // Each row counts its valid steps' body coordinates.
  const torch::Tensor steps = t.mask.to(torch::kFloat64).sum(1);
  EXPECT_TRUE(torch::allclose(e.select(1, 1), steps * static_cast<double>(P * L.body.size() * 3)));
  // The pooled rows are ComputeLoss's "3d" term of an output that holds each
  // sequence's mean 6D over its valid steps.
  const torch::Tensor m = t.mask.to(torch::kFloat32).view({B, T, 1, 1, 1});
  const auto hold = [&](const torch::Tensor& x, size_t joints) {
    const torch::Tensor v = x.reshape({B, T, P, static_cast<int64_t>(joints), 6});
    return ((v * m).sum(1, true) / m.sum(1, true)).expand_as(v).contiguous();
  };
  DsagOutput o;
  o.body = hold(in.body, L.body.size());
  o.hand = hold(in.hand, L.hand.size());
  o.duration = in.duration;
  DsagConfig c = f.config;
  c.loss_rotation = false;
  const DsagLoss loss = ComputeLoss(c, in, o, t, f.data.skeleton.parents, L.body, L.hand, L.legs);
  ASSERT_EQ(loss.terms.at(0).first, "3d");
  const double pooled = (e.select(1, 0).sum() / e.select(1, 1).sum()).item<double>();
  EXPECT_NEAR(pooled, loss.terms.at(0).second.item<double>(), 1e-6);
  EXPECT_GT(pooled, 0.005);  // the tiny data move
  // A sequence that holds one pose scores 0.
  DsagInput still = in;
  still.body = hold(in.body, L.body.size()).reshape(in.body.sizes());
  still.hand = hold(in.hand, L.hand.size()).reshape(in.hand.sizes());
  DsagTarget still_t = t;
  still_t.joints = JointsFromRotations(StreamsToSkeleton(o.body, o.hand, L.body, L.hand), t.offsets,
                                       f.data.skeleton.parents);
  const torch::Tensor zero = StaticPoseError3d(still, still_t, f.data.skeleton.parents, L.body, L.hand);
  EXPECT_LT(zero.select(1, 0).abs().max().item<double>(), 1e-3);
}

TEST(DsagTrain, OneStepLowersTheLossAndTheTinyConfigOverfits) {
  Fixture f(Builtin("tiny"));
  torch::manual_seed(1);
  DsagNet net(f.config, f.shape);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(3e-3));
  auto [in, t] = FixedBatch(f);
  net->train();
  double first_3d = 0, last_3d = 0;
  const double first = Step(net, opt, f, in, t, &first_3d);
  const double second = Step(net, opt, f, in, t);
  EXPECT_LT(second, first);
  double last = second;
  for (int k = 0; k < 80; ++k) last = Step(net, opt, f, in, t, &last_3d);
  std::printf("loss %.3f -> %.3f, 3d %.4f -> %.4f m\n", first, last, first_3d, last_3d);
  EXPECT_LT(last, first / 10) << "first " << first << " last " << last;
  // Not only the KL: the joints themselves are fitted (metres).
  EXPECT_LT(last_3d, first_3d / 4) << "first " << first_3d << " last " << last_3d;
}

TEST(DsagTrain, EveryAblationSwitchBuildsAndSteps) {
  const std::vector<std::string> switches = {
      "hand_stream=false", "attention=false", "wrist_encoder=false", "trajectory=false",
      "prior=unimodal",    "loss_3d=false",   "loss_rotation=false",  "loss_trajectory=false",
      "loss_length=false", "duration=sigmoid", "component_choice=uniform", "duration_hidden=leaky",
      "st_blocks=1",       "st_order=temporal_first", "attention_position=before",
      "st_blocks=1,st_order=temporal_first,attention_position=before",
      "st_order=temporal_first,attention_position=before,hand_stream=false"};
  for (const std::string& set : switches) {
    DsagConfig c;
    formats::ConfigBinder b;
    c.Bind(&b);
    std::string source;
    b.LoadString(GeneratorConfigText("tiny", &source), source);
    std::stringstream parts(set);
    std::string s = set;
    for (std::string one; std::getline(parts, one, ',');) b.Set(one, "test");
    Fixture f(c);
    torch::manual_seed(2);
    DsagNet net(f.config, f.shape);
    torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
    auto [in, t] = FixedBatch(f);
    const double loss = Step(net, opt, f, in, t);
    EXPECT_TRUE(std::isfinite(loss)) << s;
    net->eval();
    torch::NoGradGuard g;
    const torch::Tensor z = net->SamplePrior(torch::tensor({0, 1}, torch::kInt64));
    const DsagOutput o = net->Decode(z, in.label.narrow(0, 0, 2), in.viewpoint.narrow(0, 0, 2));
    EXPECT_EQ(o.body.size(0), 2) << s;
    EXPECT_EQ(o.body.size(1), f.shape.frames) << s;
  }
  // The shape switches change the network, and the release's shape stays the default.
  const auto count = [](const std::string& set) {
    DsagConfig c = Builtin("ntu_xpose");
    formats::ConfigBinder b;
    c.Bind(&b);
    if (!set.empty()) b.Set(set, "test");
    return DsagNet(c, ShapeOf(c, 120))->NumParameters();
  };
  const int64_t release = count("");
  EXPECT_NE(count("st_blocks=1"), release);
  EXPECT_NE(count("st_order=temporal_first"), release);
  EXPECT_NE(count("attention_position=before"), release);
  DsagConfig three = Builtin("tiny");
  three.st_blocks = 3;
  EXPECT_NE(three.Check().find("st_blocks 3 is not built"), std::string::npos) << three.Check();
}

TEST(DsagTrain, ALeakyDurationUnitThatIsNegativeForEveryInputStillLearns) {
  // The release's duration decoder starts with ReLU(Linear(E, T/16)): a unit
  // negative for every sample gets no gradient and stays dead (the tiny
  // config's two units did, docs/MODEL.md). duration_hidden=leaky keeps the
  // parameter set and lets it learn.
  const auto weight_gradient = [](const std::string& hidden, int64_t* parameters) {
    DsagConfig c = Builtin("tiny");
    c.duration_hidden = hidden;
    Fixture f(c);
    torch::manual_seed(3);
    DsagNet net(f.config, f.shape);
    *parameters = net->NumParameters();
    torch::Tensor w, bias;
    for (const auto& p : net->named_parameters()) {
      if (p.key() == "seq_decoder1.weight") w = p.value();
      if (p.key() == "seq_decoder1.bias") bias = p.value();
    }
    EXPECT_TRUE(w.defined() && bias.defined());
    {
      torch::NoGradGuard g;
      bias.fill_(-1e4);  // below zero for any input
    }
    auto [in, t] = FixedBatch(f);
    net->train();
    const DsagOutput o = net->Forward(in);
    const DsagLoss l = ComputeLoss(f.config, in, o, t, f.data.skeleton.parents, f.x.layout.body,
                                   f.x.layout.hand, f.x.layout.legs);
    l.total.backward();
    return w.grad().abs().sum().item<double>();
  };
  int64_t relu_parameters = 0, leaky_parameters = 0;
  EXPECT_EQ(weight_gradient("relu", &relu_parameters), 0.0);
  EXPECT_GT(weight_gradient("leaky", &leaky_parameters), 0.0);
  EXPECT_EQ(relu_parameters, leaky_parameters);
  DsagConfig bad = Builtin("tiny");
  bad.duration_hidden = "gelu";
  EXPECT_NE(bad.Check().find("duration_hidden"), std::string::npos);
}

std::vector<torch::Tensor> Weights(DsagNet& net) {
  std::vector<torch::Tensor> w;
  for (const auto& p : net->parameters()) w.push_back(p.detach().clone());
  return w;
}

#ifdef DSAG_WITH_GLOO
TEST(DsagDistributed, TwoRanksOnLoopbackTakeTheStepOfTheMeanGradient) {
  Fixture f(Builtin("tiny"));
  const std::vector<int64_t> halves[2] = {{0, 2, 4, 6, 8, 10}, {1, 3, 5, 7, 9, 11}};
  const auto batch = [&](int r) {
    TrainingBatch b = MakeTrainingBatch(f.x, halves[r], 3, f.data.skeleton.parents);
    b.in.noise = torch::zeros({static_cast<int64_t>(halves[r].size()), f.shape.latent});
    return b;
  };
  const auto loss_of = [&](DsagNet& net, const TrainingBatch& b) {
    const DsagOutput o = net->Forward(b.in);
    return ComputeLoss(f.config, b.in, o, b.target, f.data.skeleton.parents, f.x.layout.body, f.x.layout.hand,
                       f.x.layout.legs)
        .total;
  };
  std::vector<DsagNet> nets;
  for (int r = 0; r < 3; ++r) {
    torch::manual_seed(3);
    nets.emplace_back(f.config, f.shape);
    nets.back()->train();
  }
  // Two ranks, one thread each, a step through ProcessGroup.
  const int port = testing::FreePort();
  ASSERT_GT(port, 0);
  std::vector<std::vector<torch::Tensor>> after(2);
  std::vector<double> mean_loss(2);
  std::vector<std::string> errors(2);
  std::vector<std::thread> ranks;
  for (int r = 0; r < 2; ++r)
    ranks.emplace_back([&, r] {
      try {
        core::LaunchInfo info;
        info.rank = r;
        info.world_size = 2;
        info.master_addr = "127.0.0.1";
        info.master_port = port;
        info.launcher = "test";
        info.rendezvous_timeout_s = 60;
        const auto group = ProcessGroup::Join(info);
        torch::optim::Adam opt(nets[r]->parameters(), torch::optim::AdamOptions(1e-3).weight_decay(1e-3));
        opt.zero_grad();
        const torch::Tensor loss = loss_of(nets[r], batch(r));
        loss.backward();
        std::vector<double> extra = {loss.item<double>()};
        group->AverageGradients(nets[r]->parameters(), &extra);
        opt.step();
        mean_loss[r] = extra[0];
        after[r] = Weights(nets[r]);
        EXPECT_EQ(group->Sum({1.0, static_cast<double>(r)}), (std::vector<double>{2.0, 1.0}));
        group->Barrier();
      } catch (const std::exception& e) {
        errors[r] = e.what();
      }
    });
  for (auto& t : ranks) t.join();
  ASSERT_EQ(errors[0], "");
  ASSERT_EQ(errors[1], "");
  // One process: the gradients of both halves, averaged, one Adam step.
  DsagNet& one = nets[2];
  torch::optim::Adam opt(one->parameters(), torch::optim::AdamOptions(1e-3).weight_decay(1e-3));
  std::vector<torch::Tensor> sum;
  double losses = 0;
  for (int r = 0; r < 2; ++r) {
    opt.zero_grad();
    const torch::Tensor loss = loss_of(one, batch(r));
    loss.backward();
    losses += loss.item<double>() / 2;
    size_t k = 0;
    for (const auto& p : one->parameters()) {
      if (r == 0) sum.push_back(p.grad().defined() ? p.grad().clone() : torch::Tensor());
      else if (p.grad().defined()) sum[k] += p.grad();
      ++k;
    }
  }
  {
    size_t k = 0;
    for (auto& p : one->parameters()) {
      if (sum[k].defined()) p.mutable_grad() = sum[k] / 2;
      ++k;
    }
  }
  opt.step();
  EXPECT_NEAR(mean_loss[0], losses, 1e-6 * std::abs(losses));
  EXPECT_EQ(mean_loss[0], mean_loss[1]);
  const std::vector<torch::Tensor> want = Weights(one);
  ASSERT_EQ(after[0].size(), want.size());
  double worst = 0;
  for (size_t k = 0; k < want.size(); ++k) {
    EXPECT_TRUE(torch::equal(after[0][k], after[1][k])) << k;  // the ranks agree bit for bit
    worst = std::max(worst, (after[0][k] - want[k]).abs().max().item<double>());
  }
  EXPECT_LE(worst, 1e-5);
  // It moved: not a step of zero.
  torch::manual_seed(3);
  DsagNet fresh(f.config, f.shape);
  EXPECT_GT((Weights(fresh)[0] - want[0]).abs().max().item<double>(), 1e-5);
}
#endif

TEST(DsagDistributed, OneProcessIsAGroupOfOneAndAMissingEngineIsNamed) {
  const auto one = ProcessGroup::Join(core::LaunchInfo());
  EXPECT_EQ(one->world_size(), 1);
  EXPECT_EQ(one->Sum({2.5}), (std::vector<double>{2.5}));
  one->Barrier();
#ifndef DSAG_WITH_GLOO
  core::LaunchInfo two;
  two.world_size = 2;
  EXPECT_THROW(ProcessGroup::Join(two), core::UsageError);
#endif
}

TrainRequest Request(const std::string& out, int epochs) {
  const core::Dataset d = testing::TinyDataset(4, 24);
  TrainRequest r;
  r.source = SourceOf(d.sequences);
  r.skeleton = d.skeleton;
  r.class_names = d.class_names;
  r.class_source_ids = d.class_source_ids;
  r.fps = 30;
  r.data_path = "tiny";
  r.dataset_checksum = "tiny";
  std::string yaml;
  r.config = Builtin("tiny", &yaml);
  r.config.epochs = epochs;
  r.config.batch_size = 4;
  r.out_dir = out;
  return r;
}

TEST(DsagTrain, ResumeEqualsAnUninterruptedRun) {
  testing::TempDir dir;
  fs::create_directories(dir.File("a"));
  fs::create_directories(dir.File("b"));
  const TrainResult full = TrainGenerator(Request(dir.File("a"), 3));
  ASSERT_EQ(full.log.size(), 3u);
  TrainGenerator(Request(dir.File("b"), 1));
  TrainRequest more = Request(dir.File("b"), 3);
  more.resume = true;
  const TrainResult resumed = TrainGenerator(more);
  ASSERT_EQ(resumed.log.size(), 3u);
  const auto a = formats::ReadTorchStateDict(dir.File("a/last.pt"));
  const auto b = formats::ReadTorchStateDict(dir.File("b/last.pt"));
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) EXPECT_EQ(a[k].bytes, b[k].bytes) << a[k].name;
  EXPECT_DOUBLE_EQ(full.log.back().loss, resumed.log.back().loss);
  EXPECT_TRUE(fs::exists(dir.File("a/train.csv")));
  EXPECT_TRUE(fs::exists(dir.File("a/last.optim.pt")));
}

TEST(DsagTrain, StreamedTrainingDataGiveTheSameWeightsAsResidentData) {
  testing::TempDir dir;
  fs::create_directories(dir.File("resident"));
  fs::create_directories(dir.File("streamed"));
  const TrainRequest resident = Request(dir.File("resident"), 2);
  const int64_t n = resident.source.count;
  ASSERT_GE(n, 8);
  std::atomic<int64_t> reads{0};
  const auto counted = [&](TrainRequest r) {
    const SequenceSource inner = r.source;
    r.source.read = [inner, &reads](int64_t i) {
      ++reads;
      return inner.read(i);
    };
    return r;
  };
  reads = 0;
  const TrainResult a = TrainGenerator(counted(resident));
  EXPECT_EQ(reads.load(), n);  // one pass: the motion stays in memory
  TrainRequest streamed = counted(Request(dir.File("streamed"), 2));
  streamed.memory_bytes = 0;  // nothing fits: every batch is read again
  reads = 0;
  const TrainResult b = TrainGenerator(streamed);
  const int64_t used = n % streamed.config.batch_size == 1 ? n - 1 : n;  // a 1-row batch is dropped
  EXPECT_EQ(reads.load(), n + 2 * used);
  const auto wa = formats::ReadTorchStateDict(dir.File("resident/last.pt"));
  const auto wb = formats::ReadTorchStateDict(dir.File("streamed/last.pt"));
  ASSERT_EQ(wa.size(), wb.size());
  for (size_t k = 0; k < wa.size(); ++k) EXPECT_EQ(wa[k].bytes, wb[k].bytes) << wa[k].name;
  EXPECT_DOUBLE_EQ(a.log.back().loss, b.log.back().loss);

  // A budget above the machine's memory is cut to half of it.
  EXPECT_EQ(MemoryBudget(size_t{1} << 20), size_t{1} << 20);
  const size_t physical = static_cast<size_t>(sysconf(_SC_PHYS_PAGES)) * static_cast<size_t>(sysconf(_SC_PAGE_SIZE));
  EXPECT_LE(MemoryBudget(std::numeric_limits<size_t>::max()), physical / 2);
  EXPECT_GT(MemoryBudget(std::numeric_limits<size_t>::max()), physical / 4);

  // A read that fails mid-epoch (on the second thread) stops the training
  // with the reader's error.
  fs::create_directories(dir.File("failing"));
  TrainRequest failing = Request(dir.File("failing"), 2);
  failing.memory_bytes = 0;
  const SequenceSource inner = failing.source;
  std::atomic<int64_t> calls{0};
  failing.source.read = [inner, &calls, n](int64_t i) {
    if (++calls > n + 5) throw core::InputError("broken.h5", "/frames/rotations_6d", "a read error");
    return inner.read(i);
  };
  try {
    TrainGenerator(failing);
    ADD_FAILURE() << "expected the read error";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.h5"), std::string::npos) << e.what();
  }
}

TEST(DsagTrain, NoiseWarmupGrowsThePosteriorNoiseByEpochAndResumes) {
  DsagConfig c = Builtin("tiny");
  c.noise_warmup = 4;
  EXPECT_EQ(PosteriorNoiseScale(c, 0), 0.0);  // the first epoch: an autoencoder's steps
  EXPECT_EQ(PosteriorNoiseScale(c, 2), 0.5);
  EXPECT_EQ(PosteriorNoiseScale(c, 4), 1.0);
  EXPECT_EQ(PosteriorNoiseScale(c, 40), 1.0);
  c.noise_warmup = 0;
  EXPECT_EQ(PosteriorNoiseScale(c, 0), 1.0);  // off: the release's sampling from the start
  c.noise_warmup = -1;
  EXPECT_NE(c.Check().find("noise_warmup"), std::string::npos);

  testing::TempDir dir;
  for (const char* sub : {"plain", "a", "b"}) fs::create_directories(dir.File(sub));
  const auto warm = [&](const std::string& out, int epochs) {
    TrainRequest r = Request(out, epochs);
    r.config.noise_warmup = 3;
    return r;
  };
  TrainRequest no_warmup = Request(dir.File("plain"), 2);
  no_warmup.config.noise_warmup = 0;
  const TrainResult plain = TrainGenerator(no_warmup);
  const TrainResult full = TrainGenerator(warm(dir.File("a"), 2));
  // The same initialisation and order; only the posterior noise differs.
  ASSERT_EQ(plain.log.size(), 2u);
  EXPECT_DOUBLE_EQ(plain.log[0].lr, full.log[0].lr);
  EXPECT_NE(plain.log[0].loss, full.log[0].loss);
  TrainGenerator(warm(dir.File("b"), 1));
  TrainRequest more = warm(dir.File("b"), 2);
  more.resume = true;
  const TrainResult resumed = TrainGenerator(more);
  const auto a = formats::ReadTorchStateDict(dir.File("a/last.pt"));
  const auto b = formats::ReadTorchStateDict(dir.File("b/last.pt"));
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) EXPECT_EQ(a[k].bytes, b[k].bytes) << a[k].name;
  EXPECT_DOUBLE_EQ(full.log.back().loss, resumed.log.back().loss);
}

TEST(DsagTrain, RestartsKeepTheLowestLossSeedAndEqualItsUninterruptedRun) {
  testing::TempDir dir;
  for (const char* sub : {"run", "plain"}) fs::create_directories(dir.File(sub));
  TrainRequest r = Request(dir.File("run"), 3);
  r.config.seed = 5;
  r.config.restarts = 3;
  r.config.restart_more = 0;
  r.config.restart_epochs = 2;
  const TrainResult result = TrainGenerator(r);
  ASSERT_EQ(result.log.size(), 3u);
  const auto bytes = formats::ReadFileBytes(dir.File("run/restarts/chosen.json"));
  const nlohmann::json record = nlohmann::json::parse(bytes.begin(), bytes.end());
  ASSERT_EQ(record.at("candidates").size(), 3u);
  const int chosen = record.at("chosen_seed").get<int>();
  double lowest = 1e300;
  for (int k = 0; k < 3; ++k) {
    const nlohmann::json& c = record.at("candidates")[k];
    EXPECT_EQ(c.at("seed").get<int>(), 5 + k);
    EXPECT_TRUE(fs::exists(dir.File(fmt::format("run/restarts/seed_{}/last.pt", 5 + k))));
    lowest = std::min(lowest, c.at("loss_last_10_epochs").get<double>());
  }
  EXPECT_EQ(record.at("candidates")[chosen - 5].at("loss_last_10_epochs").get<double>(), lowest);
  // The score is the candidate's mean loss over its (two) epochs, and the
  // run goes on from that candidate: its first two epochs are the log's.
  EXPECT_DOUBLE_EQ(0.5 * (result.log[0].loss + result.log[1].loss), lowest);
  // The kept run is the chosen seed's uninterrupted one, and says so.
  TrainRequest plain = Request(dir.File("plain"), 3);
  plain.config.seed = chosen;
  const TrainResult uninterrupted = TrainGenerator(plain);
  const auto a = formats::ReadTorchStateDict(dir.File("run/last.pt"));
  const auto b = formats::ReadTorchStateDict(dir.File("plain/last.pt"));
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) EXPECT_EQ(a[k].bytes, b[k].bytes) << a[k].name;
  EXPECT_DOUBLE_EQ(uninterrupted.log.back().loss, result.log.back().loss);
  EXPECT_EQ(LoadGenerator(dir.File("run/last.pt")).info.config.seed, chosen);
  // --resume to more epochs continues the chosen run, not the selection.
  TrainRequest more = r;
  more.config.epochs = 4;
  more.resume = true;
  ASSERT_EQ(TrainGenerator(more).log.size(), 4u);
  plain.config.epochs = 4;
  plain.resume = true;
  EXPECT_DOUBLE_EQ(TrainGenerator(plain).log.back().loss,
                   LoadGenerator(dir.File("run/last.pt")).info.results.at("log").back().at("loss").get<double>());
  // Restarts are fresh initialisations: not with --init-from.
  TrainRequest init = r;
  init.init_from = dir.File("plain/last.pt");
  EXPECT_THROW(TrainGenerator(init), core::UsageError);
  r.config.restarts = 0;
  EXPECT_NE(r.config.Check().find("restarts"), std::string::npos);
}

TEST(DsagTrain, RestartsTryMoreCandidatesWhileNoneHasLeftTheStaticPlateau) {
  testing::TempDir dir;
  const auto run = [&](const std::string& name, double escape, int seed) {
    fs::create_directories(dir.File(name));
    TrainRequest r = Request(dir.File(name), 3);
    r.config.seed = seed;
    r.config.restarts = 2;
    r.config.restart_more = 2;
    r.config.restart_epochs = 2;
    r.config.restart_escape = escape;
    const TrainResult result = TrainGenerator(r);
    EXPECT_EQ(result.log.size(), 3u);
    for (const auto& e : result.log) EXPECT_GT(e.static_3d, 0.005) << e.epoch;
    const auto bytes = formats::ReadFileBytes(dir.File(name + "/restarts/chosen.json"));
    return nlohmann::json::parse(bytes.begin(), bytes.end());
  };
  // No candidate can be off the plateau: every further one is tried, and
  // the lowest loss of all four is kept.
  const nlohmann::json none = run("none", 1e-9, 5);
  ASSERT_EQ(none.at("candidates").size(), 4u);
  double lowest = 1e300;
  int lowest_seed = -1;
  std::vector<double> ratio, loss;
  for (const auto& c : none.at("candidates")) {
    EXPECT_FALSE(c.at("left_static_plateau").get<bool>());
    ratio.push_back(c.at("3d_over_static_last_10_epochs").get<double>());
    loss.push_back(c.at("loss_last_10_epochs").get<double>());
    EXPECT_GT(ratio.back(), 0.0);
    if (c.at("loss_last_10_epochs").get<double>() < lowest) {
      lowest = c.at("loss_last_10_epochs").get<double>();
      lowest_seed = c.at("seed").get<int>();
    }
  }
  EXPECT_EQ(none.at("chosen_seed").get<int>(), lowest_seed);
  // Two neighbouring candidates, best where the one with the lower ratio
  // has the higher loss, and a threshold between their ratios: only that
  // one is off the plateau, so no further candidate is tried and it is kept.
  int k = 0;
  for (int q = 0; q < 3; ++q)
    if ((ratio[q] < ratio[q + 1]) != (loss[q] < loss[q + 1])) k = q;
  ASSERT_NE(ratio[k], ratio[k + 1]);
  const int moving = ratio[k] < ratio[k + 1] ? 5 + k : 6 + k;
  const nlohmann::json one = run("one", 0.5 * (ratio[k] + ratio[k + 1]), 5 + k);
  ASSERT_EQ(one.at("candidates").size(), 2u);
  EXPECT_EQ(one.at("chosen_seed").get<int>(), moving);
  EXPECT_TRUE(one.at("candidates")[moving - 5 - k].at("left_static_plateau").get<bool>());
  EXPECT_FALSE(one.at("candidates")[6 + k - moving].at("left_static_plateau").get<bool>());
  // The same candidates score the same in both runs.
  for (int q = 0; q < 2; ++q)
    EXPECT_DOUBLE_EQ(one.at("candidates")[q].at("loss_last_10_epochs").get<double>(), loss[k + q]);
  DsagConfig c = Request("x", 1).config;
  c.restart_escape = 0;
  EXPECT_NE(c.Check().find("restart_escape"), std::string::npos);
  c.restart_escape = 0.75;
  c.restart_more = 100;
  EXPECT_NE(c.Check().find("restart_more"), std::string::npos);
}

TEST(TorchRuntime, ThreadsGoToLibtorchAndOpenBlasStaysSingleThreaded) {
  // Every torch command sets its threads here: libtorch gets them, OpenBLAS
  // keeps one (its pool spun against libtorch's threads: training 2-4x slower).
  const int before = TorchThreads();
  SetTorchThreads(2);
  EXPECT_EQ(TorchThreads(), 2);
  EXPECT_EQ(openblas_get_num_threads(), 1);
  SetTorchThreads(before);
}

TEST(DsagGenerate, SameSeedSameSamplesAndLengthsFromTheCurve) {
  testing::TempDir dir;
  TrainGenerator(Request(dir.path(), 1));
  const LoadedGenerator g = LoadGenerator(dir.File("last.pt"));
  EXPECT_EQ(g.info.class_actors, (std::vector<int>{1, 1, 2}));
  GenerateRequest req;
  req.labels = {0, 1, 2, 2};
  req.seed = 5;
  const auto a = Generate(g, req);
  const auto b = Generate(g, req);
  ASSERT_EQ(a.size(), 4u);
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].num_frames, b[k].num_frames);
    EXPECT_EQ(a[k].actors[0].joints, b[k].actors[0].joints);
    EXPECT_EQ(a[k].num_frames % g.info.config.stride, 0);
    EXPECT_GE(a[k].num_frames, g.info.config.stride);
    EXPECT_LE(a[k].num_frames, g.info.config.frames * g.info.config.stride);
    EXPECT_EQ(a[k].actors.size(), k < 2 ? 1u : 2u);
    EXPECT_EQ(a[k].label, req.labels[k]);
  }
  // Generated trajectories start where a training sequence of the class
  // started (the data's frame), not at the origin.
  ASSERT_EQ(g.info.start_roots.size(), g.info.viewpoint_labels.size() * 3);
  for (size_t k = 0; k < a.size(); ++k) {
    double best = 1e9;
    for (size_t v = 0; v < g.info.viewpoint_labels.size(); ++v) {
      if (g.info.viewpoint_labels[v] != a[k].label) continue;
      double d = 0;
      for (int c = 0; c < 3; ++c) d += std::pow(a[k].actors[0].root[c] - g.info.start_roots[3 * v + c], 2);
      best = std::min(best, std::sqrt(d));
    }
    EXPECT_LT(best, 0.5) << k;
  }
  req.seed = 6;
  const auto c = Generate(g, req);
  EXPECT_NE(a[0].actors[0].joints, c[0].actors[0].joints);
}

TEST(DsagCheckpoint, RoundTripKeepsTheNetwork) {
  testing::TempDir dir;
  TrainGenerator(Request(dir.path(), 0));
  LoadedGenerator a = LoadGenerator(dir.File("last.pt"));
  SaveGenerator(dir.File("copy.pt"), *a.net, a.info);
  LoadedGenerator b = LoadGenerator(dir.File("copy.pt"));
  EXPECT_EQ(ToJson(a.info).dump(), ToJson(b.info).dump());
  torch::NoGradGuard g;
  const torch::Tensor z = torch::randn({2, a.info.config.latent});
  const torch::Tensor y = torch::eye(3).narrow(0, 0, 2);
  const torch::Tensor v = torch::randn({2, 6});
  EXPECT_TRUE(torch::equal(a.net->Decode(z, y, v).body, b.net->Decode(z, y, v).body));
  // A sidecar that lies about the classes is refused with the field named.
  nlohmann::ordered_json j = ToJson(a.info);
  j["classes"][0]["actors"] = 7;
  try {
    GeneratorInfoFromJson(j, "x.json");
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("classes.actors"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace dsag::model
