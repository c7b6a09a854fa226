#include "classifier/ctrgcn.h"
#include "tests/classifier/perturb.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <set>

#include "classifier/checkpoint.h"
#include "classifier/graph.h"
#include "classifier/train.h"
#include "formats/config.h"
#include "core/error.h"
#include "core/skeleton.h"
#include "tests/support/test_files.h"

namespace dsag::classifier {
namespace {

CtrGcn Make(const ArchSpec& spec, const char* topology, int classes) {
  const core::Skeleton s = core::SkeletonFromId(topology);
  CtrGcn m(spec, classes, s.num_joints(), SpatialGraph(s.parents));
  InitLikeReference(*m);
  return m;
}

TEST(CtrGcnTest, HasTheReferenceParameterCountOnNtu25) {
  // Uason-Chen/CTR-GCN Model(num_class=120, num_point=25, num_person=2):
  // sum(p.numel() for p in model.parameters()).
  CtrGcn m = Make(CtrGcnSpec(), "ntu25", 120);
  EXPECT_EQ(m->NumParameters(), 1462092);
}

TEST(CtrGcnTest, NamesParametersAndBuffersAsTheReference) {
  CtrGcn m = Make(CtrGcnSpec(), "ntu25", 60);
  std::set<std::string> names;
  for (const auto& [n, t] : NamedState(*m)) names.insert(n);
  for (const char* n :
       {"data_bn.weight", "data_bn.running_var", "data_bn.num_batches_tracked", "l1.gcn1.PA",
        "l1.gcn1.alpha", "l1.gcn1.convs.0.conv1.weight", "l1.gcn1.convs.2.conv4.bias",
        "l1.gcn1.down.0.weight", "l1.gcn1.down.1.running_mean", "l1.gcn1.bn.weight",
        "l1.tcn1.branches.0.0.weight", "l1.tcn1.branches.0.1.weight",
        "l1.tcn1.branches.0.3.conv.weight", "l1.tcn1.branches.1.3.bn.running_var",
        "l1.tcn1.branches.2.4.weight", "l1.tcn1.branches.3.1.bias", "l5.residual.conv.weight",
        "l5.residual.bn.num_batches_tracked", "l8.gcn1.down.0.weight", "l10.gcn1.convs.1.conv3.weight",
        "fc.weight", "fc.bias"})
    EXPECT_TRUE(names.count(n)) << n;
  // Units with identity residuals have no residual module; l2's gcn has no down.
  for (const char* n : {"l1.residual.conv.weight", "l2.residual.conv.weight", "l2.gcn1.down.0.weight"})
    EXPECT_FALSE(names.count(n)) << n;
  // len(Model(num_class=60, num_point=25).state_dict()) in the reference:
  // parameters and buffers, num_batches_tracked included.
  EXPECT_EQ(names.size(), 822u);
}

TEST(CtrGcnTest, InitialisesAsTheReference) {
  torch::manual_seed(3);
  CtrGcn m = Make(CtrGcnSpec(), "smpl24", 10);
  for (const auto& [n, t] : NamedState(*m)) {
    if (n == "l3.gcn1.bn.weight") {
      EXPECT_NEAR(t.mean().item<double>(), 1e-6, 1e-12);
    }
    if (n == "l3.gcn1.convs.0.conv1.bias") {
      EXPECT_EQ(t.abs().max().item<double>(), 0.0);
    }
    if (n == "l3.gcn1.alpha") {
      EXPECT_EQ(t.item<double>(), 0.0);
    }
    if (n == "l3.tcn1.branches.0.1.weight") {
      EXPECT_NEAR(t.mean().item<double>(), 1.0, 0.02);  // N(1, 0.02)
      EXPECT_GT(t.std().item<double>(), 0.005);
    }
    if (n == "l3.gcn1.convs.0.conv3.weight") {  // kaiming fan_out: std sqrt(2 / out)
      EXPECT_NEAR(t.std().item<double>(), std::sqrt(2.0 / 64), 0.02);
    }
  }
}

TEST(CtrGcnTest, FastEvalPathEqualsTheReferenceOrder) {
  torch::manual_seed(1);
  // With random batch-norm statistics activations grow about 3x per unit, so
  // over ten units float rounding differences of the two orders grow chaotic
  // (1e-3 relative); five full-width units cover every kind of unit.
  ArchSpec five = CtrGcnSpec();
  five.channels = {64, 64, 64, 64, 128};
  five.strides = {1, 1, 1, 1, 2};
  for (const ArchSpec& spec : {CtrGcnLiteSpec(), five}) {
    CtrGcn m = Make(spec, "smpl24", 7);
    PerturbForEval(*m, 0.7);
    m->eval();
    const torch::Tensor x = torch::randn({3, 3, spec.window, 24, 2});
    torch::InferenceMode guard;
    SetFastEval(false);
    const Output ref = m->Forward(x);
    SetFastEval(true);
    // The fused relation products split their work over ATen's threads
    // (classifier/parallel.h). One thread and two agree to float rounding:
    // libtorch's own convolutions round differently per thread count (its
    // reference order differs by about 1e-7 relative too).
    const int threads = at::get_num_threads();
    at::set_num_threads(1);
    const Output one = m->Forward(x);
    at::set_num_threads(2);
    const Output fast = m->Forward(x);
    at::set_num_threads(threads);
    EXPECT_LT((ref.logits - fast.logits).abs().max().item<double>(),
              1e-4 * (1 + ref.logits.abs().max().item<double>()))
        << spec.arch;
    EXPECT_LT((ref.features - fast.features).abs().max().item<double>(),
              1e-4 * (1 + ref.features.abs().max().item<double>()));
    EXPECT_EQ(fast.features.size(1), spec.channels.back());
  }
}

TEST(CtrGcnTest, RelationProductAndItsGradientsEqualMatmulsOnAnyThreadCount) {
  torch::manual_seed(5);
  const torch::Tensor x0 = torch::randn({3, 5, 7, 6});
  // r not contiguous, as the training path may hand it over.
  const torch::Tensor r0 = torch::randn({3, 5, 6, 4}).transpose(-1, -2);
  const torch::Tensor w = torch::randn({3, 5, 7, 4});
  const auto run = [&](bool ours, int threads) {
    const int before = at::get_num_threads();
    at::set_num_threads(threads);
    const torch::Tensor x = x0.clone().requires_grad_(true), r = r0.detach().requires_grad_(true);
    const torch::Tensor y = ours ? RelationMatmul(x, r) : torch::matmul(x, r.transpose(-1, -2));
    (y * w).sum().backward();
    at::set_num_threads(before);
    return std::vector<torch::Tensor>{y.detach(), x.grad(), r.grad()};
  };
  const auto reference = run(false, 1), one = run(true, 1), two = run(true, 2);
  ASSERT_EQ(one[0].sizes(), reference[0].sizes());
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_LT((one[i] - reference[i]).abs().max().item<double>(), 1e-5) << i;
    EXPECT_TRUE(torch::equal(one[i], two[i])) << i;
  }
  // Other dtypes go through torch::matmul.
  const torch::Tensor xd = x0.to(torch::kFloat64), rd = r0.to(torch::kFloat64);
  EXPECT_TRUE(torch::allclose(RelationMatmul(xd, rd), torch::matmul(xd, rd.transpose(-1, -2))));
}

TEST(CheckpointTest, SavesAndLoadsWeightsAndSidecar) {
  testing::TempDir dir;
  ClassifierInfo info;
  info.spec = CtrGcnLiteSpec();
  info.skeleton = core::SkeletonFromId("smpl24");
  info.transform = DefaultTransform(info.skeleton, info.spec.window, 2);
  info.transform.face_front = true;
  info.transform.hands_from_wrist = true;
  info.class_names = {"a", "b", "c"};
  info.class_source_ids = {1, 2, 7};
  torch::manual_seed(0);
  Network m = MakeNetwork(info);
  m->eval();
  const std::string path = dir.File("clf.pt");
  SaveClassifier(path, *m, info);
  EXPECT_EQ(SidecarPath(path), dir.File("clf.json"));
  LoadedClassifier back = LoadClassifier(path);
  EXPECT_EQ(back.info.class_source_ids, info.class_source_ids);
  EXPECT_EQ(back.info.skeleton.Id(), "smpl24");
  EXPECT_TRUE(back.info.transform.face_front);
  EXPECT_TRUE(back.info.transform.hands_from_wrist);
  EXPECT_EQ(back.info.transform.wrist_of, info.transform.wrist_of);
  for (int k = 0; k < 4; ++k) EXPECT_EQ(back.info.transform.facing_joints[k], info.transform.facing_joints[k]);
  const torch::Tensor x = torch::randn({2, 3, info.spec.window, 24, 2});
  torch::InferenceMode g;
  EXPECT_TRUE(torch::equal(m->Forward(x).logits, back.model->Forward(x).logits));
}

TEST(CheckpointTest, RefusesAStateDictThatDoesNotFitNamingTheTensors) {
  ClassifierInfo info;
  info.spec = CtrGcnLiteSpec();
  info.skeleton = core::SkeletonFromId("smpl24");
  info.transform = DefaultTransform(info.skeleton, info.spec.window, 2);
  info.class_names = {"a", "b"};
  info.class_source_ids = {1, 2};
  Network m = MakeNetwork(info);
  std::vector<formats::TorchTensor> state = ExportState(*m);
  state.erase(state.begin());                           // data_bn.weight missing
  state.back().shape = {3};                             // fc.bias misshapen
  state.back().bytes.resize(3 * 4);
  state.push_back(state.front());
  state.back().name = "l9.extra";                       // unexpected
  try {
    ImportState(*m, state, "w.pt");
    FAIL() << "accepted";
  } catch (const core::InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("missing data_bn.weight"), std::string::npos) << msg;
    EXPECT_NE(msg.find("unexpected l9.extra"), std::string::npos) << msg;
    EXPECT_NE(msg.find("misshapen fc.bias (file (3), model (2))"), std::string::npos) << msg;
  }
}

std::string SourcePath(const std::string& relative) {
  const char* root = std::getenv("DSAG_SOURCE_DIR");
  return std::string(root && *root ? root : ".") + "/" + relative;
}

TEST(ClassifierConfigTest, ShippedConfigsLoadAndTheLiteOneEqualsTheDefaults) {
  TrainOptions defaults;
  formats::ConfigBinder d;
  defaults.Bind(&d);
  for (const char* file : {"configs/classifier.yaml", "configs/classifier_ctrgcn.yaml"}) {
    TrainOptions o;
    formats::ConfigBinder b;
    o.Bind(&b);
    b.LoadFile(SourcePath(file));
    EXPECT_EQ(o.Check(), "") << file;
    if (std::string(file) == "configs/classifier.yaml") {
      EXPECT_EQ(b.Dump(), d.Dump());
    } else {
      EXPECT_EQ(o.arch, "ctrgcn");
      EXPECT_EQ(o.epochs, 65);
      EXPECT_EQ(o.lr_steps, (std::vector<int>{35, 55}));
    }
  }
}

}  // namespace
}  // namespace dsag::classifier
