// --extractor: TorchScript modules written by python3-torch (tests/
// classifier/extractor_modules.py) run on a set, features equal to
// PyTorch's; every way a module or its sidecar breaks the contract is named.
#include "classifier/extractor.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "formats/motion_set.h"
#include "formats/npy.h"
#include "tests/support/test_files.h"

namespace dsag::classifier {
namespace {

class Extractor : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    std::string out;
    ASSERT_EQ(testing::RunShell("'" DSAG_PYTHON "' '" + testing::SourcePath("tests/classifier/extractor_modules.py") +
                                    "' '" + dir_->path() + "'",
                                &out),
              0)
        << out;
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string File(const std::string& name) { return dir_->File(name); }
  static formats::MotionSet Set() {
    formats::MotionSpec spec;
    spec.path = File("set.npz");
    return formats::MotionSet::Open(spec);
  }
  static std::string MessageOf(const std::string& module) {
    try {
      ScriptExtractor e = ScriptExtractor::Load(File(module));
      e.Run(Set());
    } catch (const core::InputError& err) {
      return err.what();
    }
    return "no error";
  }
  static void Rewrite(const std::string& name, const std::string& json) {
    std::ofstream(File(name)) << json;
  }
  static testing::TempDir* dir_;
};
testing::TempDir* Extractor::dir_ = nullptr;

void ExpectClose(const std::vector<float>& got, const formats::NpyArray& want, double tol) {
  const std::vector<float> w = want.ToFloat();
  ASSERT_EQ(got.size(), w.size());
  double worst = 0;
  for (size_t k = 0; k < w.size(); ++k) worst = std::max(worst, std::abs(double(got[k]) - w[k]));
  EXPECT_LE(worst, tol);
}

TEST_F(Extractor, AGruOverFlattenedJointsGivesPyTorchsFeatures) {
  ScriptExtractor e = ScriptExtractor::Load(File("gru.pt"));
  EXPECT_EQ(e.layout(), "ntc");
  EXPECT_EQ(e.info().skeleton.Id(), "smpl24");
  EXPECT_EQ(e.info().class_names, (std::vector<std::string>{"warm_up", "walk", "run"}));
  const formats::MotionSet set = Set();
  const Inference r = e.Run(set, /*batch_size=*/2);  // batches of 2, 2, 1
  EXPECT_EQ(r.n, 5);
  EXPECT_EQ(r.dim, 30);
  EXPECT_EQ(r.classes, 3);
  const formats::NpzArchive want = formats::ReadNpz(File("gru_expected.npz"));
  ExpectClose(r.features, want.at("features"), 1e-5);
  ExpectClose(r.logits, want.at("logits"), 1e-5);
}

TEST_F(Extractor, CtrGcnsLayoutIsCentredAndPaddedToTheActorSlots) {
  ScriptExtractor e = ScriptExtractor::Load(File("graph.pt"));
  const Inference r = e.Run(Set());
  EXPECT_EQ(r.dim, 8);
  EXPECT_EQ(e.info().spec.channels, (std::vector<int>{8}));  // learnt from the first batch
  const formats::NpzArchive want = formats::ReadNpz(File("graph_expected.npz"));
  ExpectClose(r.features, want.at("features"), 1e-5);
  ExpectClose(r.logits, want.at("logits"), 1e-5);
}

TEST_F(Extractor, ModulesThatBreakTheContractAreNamed) {
  std::string m = MessageOf("one.pt");
  EXPECT_NE(m.find("one.pt"), std::string::npos) << m;
  EXPECT_NE(m.find("tuple (logits, features)"), std::string::npos) << m;
  m = MessageOf("wide.pt");
  EXPECT_NE(m.find("logits have shape (5, 7), expected (5, 3)"), std::string::npos) << m;
  m = MessageOf("nan.pt");
  EXPECT_NE(m.find("non-finite"), std::string::npos) << m;
  // A sidecar that says 29 features for a module that gives 30.
  std::filesystem::copy_file(File("gru.pt"), File("gru29.pt"));
  Rewrite("gru29.json", R"({"format": "dsag-extractor", "topology": "smpl24", "classes": ["a", "b", "c"],
                           "input": {"layout": "ntc", "frames": 60}, "features": 29})");
  m = MessageOf("gru29.pt");
  EXPECT_NE(m.find("features are 30 wide, the sidecar says 29"), std::string::npos) << m;
  // An input the module cannot take: 2 persons flattened are 144 values, not 72.
  Rewrite("gru29.json", R"({"format": "dsag-extractor", "topology": "smpl24", "classes": ["a", "b", "c"],
                           "input": {"layout": "ntc", "frames": 60, "persons": 2}})");
  m = MessageOf("gru29.pt");
  EXPECT_NE(m.find("forward of an input 5x60x144 failed"), std::string::npos) << m;
}

TEST_F(Extractor, SidecarsThatAreIncompleteOrWrongAreNamed) {
  const auto message = [&](const std::string& json) {
    Rewrite("wide.json", json);
    return MessageOf("wide.pt");
  };
  const std::string head = R"({"format": "dsag-extractor", "topology": )";
  EXPECT_NE(message(head + R"("smpl99", "classes": ["a"], "input": {"layout": "ntc", "frames": 60}})")
                .find("topology: 'smpl99'"),
            std::string::npos);
  EXPECT_NE(message(head + R"("smpl24", "classes": [], "input": {"layout": "ntc", "frames": 60}})").find("classes"),
            std::string::npos);
  EXPECT_NE(message(head + R"("smpl24", "classes": ["a"], "input": {"layout": "nhwc", "frames": 60}})")
                .find("input.layout"),
            std::string::npos);
  EXPECT_NE(message(head + R"("smpl24", "classes": ["a"], "input": {"layout": "ntc"}})").find("input.frames"),
            std::string::npos);
  EXPECT_NE(message(head + R"("smpl24", "classes": ["a"], "input": {"layout": "ntc", "frames": 60,
                               "center_joint": "nose"}})")
                .find("input.center_joint"),
            std::string::npos);
  EXPECT_NE(message(head + R"("smpl24", "classes": ["a", "b"], "class_source_ids": [1],
                               "input": {"layout": "ntc", "frames": 60}})")
                .find("class_source_ids"),
            std::string::npos);
  EXPECT_NE(message(R"({"format": "other"})").find("format"), std::string::npos);
  EXPECT_NE(message("not json").find("is not JSON"), std::string::npos);
  std::filesystem::remove(File("wide.json"));
  EXPECT_NE(MessageOf("wide.pt").find("wide.json"), std::string::npos);
  // A file that is not TorchScript.
  std::ofstream(File("junk.pt")) << "junk";
  Rewrite("junk.json", R"({"format": "dsag-extractor", "topology": "smpl24", "classes": ["a"],
                          "input": {"layout": "ntc", "frames": 60}})");
  EXPECT_NE(MessageOf("junk.pt").find("not a TorchScript module"), std::string::npos);
}

}  // namespace
}  // namespace dsag::classifier
