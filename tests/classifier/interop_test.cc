// dsag's CTR-GCN against the PyTorch restatement of the reference
// (tests/classifier/ctrgcn_reference.py) with Debian's python3-torch: the
// same weights and input give the same logits, in both directions.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "classifier/a2m_gru.h"
#include "classifier/checkpoint.h"
#include "classifier/ctrgcn.h"
#include "tests/classifier/perturb.h"
#include "formats/npy.h"
#include "formats/torch_state_dict.h"
#include "tests/support/test_files.h"

namespace dsag::classifier {
namespace {

namespace fs = std::filesystem;

std::string Script(const char* name = "interop_check.py") {
  if (const char* root = std::getenv("DSAG_SOURCE_DIR"); root && *root)
    return (fs::path(root) / "tests/classifier" / name).string();
  return (fs::path(__FILE__).parent_path() / name).string();
}

bool HaveTorch() {
  return std::system("'" DSAG_PYTHON "' -c 'import torch, numpy' > /dev/null 2>&1") == 0;
}

torch::Tensor FromNpy(const formats::NpyArray& a) {
  std::vector<float> v = a.ToFloat();
  return torch::from_blob(v.data(), a.shape, torch::kFloat32).clone();
}

void RoundTrip(const ArchSpec& spec) {
  testing::TempDir dir;
  ClassifierInfo info;
  info.spec = spec;
  info.skeleton = core::SkeletonFromId("smpl24");
  info.transform = DefaultTransform(info.skeleton, spec.window, 2);
  for (int c = 0; c < 6; ++c) {
    info.class_names.push_back("class " + std::to_string(c));
    info.class_source_ids.push_back(c + 1);
  }
  torch::manual_seed(11);
  Network m = MakeNetwork(info);
  PerturbForEval(*m, 0.6);
  m->eval();
  SaveClassifier(dir.File("clf.pt"), *m, info);
  const torch::Tensor x = torch::randn({3, 3, spec.window, 24, 2});
  std::vector<float> xv(x.data_ptr<float>(), x.data_ptr<float>() + x.numel());
  formats::WriteNpy(dir.File("x.npy"), formats::NpyArray::FromFloat({3, 3, spec.window, 24, 2}, xv));
  torch::Tensor logits;
  {
    torch::InferenceMode g;
    logits = m->Forward(x).logits.contiguous();
  }
  std::vector<float> lv(logits.data_ptr<float>(), logits.data_ptr<float>() + logits.numel());
  formats::WriteNpy(dir.File("logits_cpp.npy"), formats::NpyArray::FromFloat({3, 6}, lv));

  std::string parents;
  for (int p : info.skeleton.parents) parents += (parents.empty() ? "" : ",") + std::to_string(p);
  const std::string cmd = "'" DSAG_PYTHON "' '" + Script() + "' '" + dir.path() + "' " + spec.arch +
                          " 6 " + parents;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;

  // PyTorch's torch.save(model.state_dict()) into dsag.
  Network back = MakeNetwork(info);
  ImportState(*back, formats::ReadTorchStateDict(dir.File("py_state.pt")), "py_state.pt");
  back->eval();
  const torch::Tensor want = FromNpy(formats::ReadNpy(dir.File("logits_py.npy")));
  torch::InferenceMode g;
  const torch::Tensor got = back->Forward(x).logits;
  const double err = (got - want).abs().max().item<double>() / (1 + want.abs().max().item<double>());
  EXPECT_LE(err, 1e-4) << spec.arch;
  for (auto& [n, t] : NamedState(*back))
    if (n == "l1.gcn1.alpha") {
      EXPECT_FLOAT_EQ(t.item<float>(), 0.3f);
    }
}

TEST(ClassifierInteropTest, LiteWeightsGoBothWaysWithPyTorch) {
  if (!HaveTorch()) GTEST_SKIP() << DSAG_PYTHON << " lacks torch";
  RoundTrip(CtrGcnLiteSpec());
}

TEST(ClassifierInteropTest, FullCtrGcnWeightsGoBothWaysWithPyTorch) {
  if (!HaveTorch()) GTEST_SKIP() << DSAG_PYTHON << " lacks torch";
  RoundTrip(CtrGcnSpec());
}

void WriteTensor(const std::string& path, const torch::Tensor& t) {
  const torch::Tensor c = t.contiguous();
  std::vector<float> v(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  formats::WriteNpy(path, formats::NpyArray::FromFloat(std::vector<int64_t>(c.sizes().begin(), c.sizes().end()), v));
}

double RelativeError(const torch::Tensor& got, const torch::Tensor& want) {
  return (got - want).abs().max().item<double>() / (1 + want.abs().max().item<double>());
}

ClassifierInfo A2mInfo(const char* hidden_init) {
  ClassifierInfo info;
  info.spec = A2mGruSpec();
  info.spec.hidden_init = hidden_init;
  info.skeleton = core::SkeletonFromId("smpl24");
  info.transform = TransformForArch(info.spec, info.skeleton);
  for (int c = 0; c < 12; ++c) {
    info.class_names.push_back("class " + std::to_string(c));
    info.class_source_ids.push_back(c + 1);
  }
  return info;
}

TEST(ClassifierInteropTest, A2mGruHasTheReferenceShapeAndNames) {
  torch::manual_seed(1);
  const Network m = MakeNetwork(A2mInfo("randn"));
  EXPECT_EQ(m->NumParameters(), 180882);  // MotionDiscriminator(72, 128, 2, output_size=12)
  std::vector<std::string> names;
  for (auto& [n, t] : NamedState(*m)) names.push_back(n);
  const std::vector<std::string> want = {
      "recurrent.weight_ih_l0", "recurrent.weight_hh_l0", "recurrent.bias_ih_l0", "recurrent.bias_hh_l0",
      "recurrent.weight_ih_l1", "recurrent.weight_hh_l1", "recurrent.bias_ih_l1", "recurrent.bias_hh_l1",
      "linear1.weight",         "linear1.bias",           "linear2.weight",       "linear2.bias"};
  EXPECT_EQ(names, want);
  EXPECT_EQ(m->feature_dim(), 30);
}

TEST(ClassifierInteropTest, A2mGruInitialStateIsPerSequenceAndDeterministic) {
  torch::manual_seed(2);
  const Network m = MakeNetwork(A2mInfo("randn"));
  m->eval();
  const torch::Tensor x = torch::randn({3, 3, 60, 24, 1});
  torch::InferenceMode g;
  const Output all = m->Forward(x);
  const Output again = m->Forward(x);
  EXPECT_TRUE(torch::equal(all.logits, again.logits));
  // Row 1 alone gives what it gives in the batch: its h0 depends on its input only.
  const Output one = m->Forward(x.slice(0, 1, 2));
  EXPECT_LE(RelativeError(one.features, all.features.slice(0, 1, 2)), 1e-6);
  const torch::Tensor h0 = std::static_pointer_cast<A2mGruImpl>(m)->InitialHidden(x);
  EXPECT_EQ(h0.sizes(), (std::vector<int64_t>{2, 3, 128}));
  EXPECT_NEAR(h0.std().item<double>(), 1.0, 0.1);
  EXPECT_FALSE(torch::equal(h0[0][0], h0[0][1]));
  // zeros: another initial state, other outputs (on a short clip: over 60
  // frames a GRU with random weights forgets h0 to 1e-7).
  const Network z = MakeNetwork(A2mInfo("zeros"));
  ImportState(*z, ExportState(*m), "same weights");
  z->eval();
  const torch::Tensor clip = x.slice(2, 0, 4);
  EXPECT_GT((z->Forward(clip).features - m->Forward(clip).features).abs().max().item<double>(), 1e-3);
}

TEST(ClassifierInteropTest, A2mGruFusedEvalEqualsLibtorchsGru) {
  torch::manual_seed(3);
  const Network m = MakeNetwork(A2mInfo("randn"));
  m->eval();
  // Ordinary inputs, and inputs 30 times larger that saturate every gate.
  for (double scale : {0.5, 30.0}) {
    const torch::Tensor x = torch::randn({19, 3, 60, 24, 1}) * scale;
    Output fused, reference;
    {
      torch::InferenceMode g;
      // The sequences are spread over ATen's threads in groups of 8 (19: two
      // groups on one thread, one on the other); one thread gives the same
      // features, bit for bit.
      const int threads = at::get_num_threads();
      at::set_num_threads(1);
      const Output one = m->Forward(x);
      at::set_num_threads(2);
      fused = m->Forward(x);
      at::set_num_threads(threads);
      EXPECT_TRUE(torch::equal(one.features, fused.features)) << scale;
      SetFastEval(false);
      reference = m->Forward(x);
      SetFastEval(true);
    }
    EXPECT_LE(RelativeError(fused.features, reference.features), 1e-5) << scale;
    EXPECT_LE(RelativeError(fused.logits, reference.logits), 1e-5) << scale;
  }
}

TEST(ClassifierInteropTest, A2mGruFusedTrainingGradientsEqualLibtorchsGru) {
  torch::manual_seed(6);
  const Network m = MakeNetwork(A2mInfo("randn"));
  m->train();
  // 19 sequences: groups of 8, 8 and 3 over the threads; short clips so that
  // the gradient reaches the first frames.
  for (double scale : {0.5, 3.0}) {
    const torch::Tensor x = (torch::randn({19, 3, 12, 24, 1}) * scale).requires_grad_(true);
    const torch::Tensor y = torch::randint(0, 12, {19}, torch::kInt64);
    const auto run = [&](bool fused, int threads) {
      const int before = at::get_num_threads();
      at::set_num_threads(threads);
      SetFastEval(fused);
      for (auto& p : m->parameters()) p.mutable_grad() = torch::Tensor();
      x.mutable_grad() = torch::Tensor();
      const Output out = m->Forward(x);
      torch::nn::functional::cross_entropy(out.logits, y).backward();
      SetFastEval(true);
      at::set_num_threads(before);
      std::vector<torch::Tensor> got = {out.logits.detach(), x.grad().clone()};
      for (const torch::Tensor& p : m->parameters()) got.push_back(p.grad().clone());
      return got;
    };
    const auto reference = run(false, 1), one = run(true, 1), two = run(true, 2);
    ASSERT_EQ(one.size(), reference.size());
    for (size_t i = 0; i < one.size(); ++i) {
      EXPECT_LE(RelativeError(one[i], reference[i]), 1e-4) << scale << " tensor " << i;
      EXPECT_TRUE(torch::equal(one[i], two[i])) << scale << " tensor " << i;
    }
  }
}

TEST(ClassifierInteropTest, A2mGruWeightsGoBothWaysWithPyTorch) {
  if (!HaveTorch()) GTEST_SKIP() << DSAG_PYTHON << " lacks torch";
  testing::TempDir dir;
  const ClassifierInfo info = A2mInfo("randn");
  torch::manual_seed(4);
  const Network m = MakeNetwork(info);
  m->eval();
  SaveClassifier(dir.File("clf.pt"), *m, info);
  const torch::Tensor x = torch::randn({4, 3, 60, 24, 1}) * 0.5;
  WriteTensor(dir.File("x.npy"), x);
  WriteTensor(dir.File("h0.npy"), std::static_pointer_cast<A2mGruImpl>(m)->InitialHidden(x));
  {
    torch::InferenceMode g;
    const Output y = m->Forward(x);  // with the randn h0 it draws itself
    WriteTensor(dir.File("logits_cpp.npy"), y.logits);
    WriteTensor(dir.File("features_cpp.npy"), y.features);
  }
  const std::string cmd = "'" DSAG_PYTHON "' '" + Script("a2m_interop_check.py") + "' '" + dir.path() + "' 12 72";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;

  // action2motion's checkpoint dict, {"model": state_dict}, into dsag.
  const Network back = MakeNetwork(A2mInfo("zeros"));
  ImportState(*back, formats::ReadTorchStateDict(dir.File("py_ckpt.pt"), formats::TorchReadOptions{"model"}),
              "py_ckpt.pt");
  back->eval();
  torch::InferenceMode g;
  const Output y = back->Forward(x);
  EXPECT_LE(RelativeError(y.logits, FromNpy(formats::ReadNpy(dir.File("logits_py.npy")))), 1e-4);
  EXPECT_LE(RelativeError(y.features, FromNpy(formats::ReadNpy(dir.File("features_py.npy")))), 1e-4);
}

}  // namespace
}  // namespace dsag::classifier
