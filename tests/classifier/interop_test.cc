// dsag's CTR-GCN against the PyTorch restatement of the reference
// (tests/classifier/ctrgcn_reference.py) with Debian's python3-torch: the
// same weights and input give the same logits, in both directions.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "classifier/checkpoint.h"
#include "classifier/ctrgcn.h"
#include "tests/classifier/perturb.h"
#include "formats/npy.h"
#include "formats/torch_state_dict.h"
#include "tests/support/test_files.h"

namespace dsag::classifier {
namespace {

namespace fs = std::filesystem;

std::string Script() {
  if (const char* root = std::getenv("DSAG_SOURCE_DIR"); root && *root)
    return (fs::path(root) / "tests/classifier/interop_check.py").string();
  return (fs::path(__FILE__).parent_path() / "interop_check.py").string();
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
  CtrGcn m = MakeNetwork(info);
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
  CtrGcn back = MakeNetwork(info);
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

}  // namespace
}  // namespace dsag::classifier
