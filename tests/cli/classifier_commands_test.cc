// dsag classifier as a user runs it: train, eval, features, export, import,
// describe, resume, and the errors a user meets.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "formats/dataset.h"
#include "formats/npy.h"
#include "formats/torch_state_dict.h"
#include "tests/cli/run_dsag.h"
#include "tests/cli/tiny_dataset.h"

namespace dsag::testing {
namespace {

namespace fs = std::filesystem;

// 3 classes x 6 sequences, the cross_subject split alternating.
std::string WriteData(const TempDir& dir, const std::string& name, std::vector<int> ids = {1, 2, 58}) {
  core::Dataset d = TinyDataset(6, 40);
  d.class_source_ids = ids;
  for (auto& s : d.sequences) {
    const uint8_t part = s.splits.at("xsub");
    s.splits.clear();
    s.splits["cross_subject"] = part;
  }
  const std::string path = dir.File(name);
  formats::WriteDataset(path, d);
  return path;
}

class ClassifierCommandsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    data_ = WriteData(*dir_, "data.h5");
    const CommandResult r = RunDsag({"classifier", "train", "--data", data_, "--split", "xsub",
                                     "--epochs", "2", "--set", "batch_size=4", "--out",
                                     dir_->File("clf.pt"), "--json", "--threads", "2"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    train_ = nlohmann::json::parse(r.out);
  }
  static void TearDownTestSuite() { delete dir_; }
  static TempDir* dir_;
  static std::string data_;
  static nlohmann::json train_;
};
TempDir* ClassifierCommandsTest::dir_ = nullptr;
std::string ClassifierCommandsTest::data_;
nlohmann::json ClassifierCommandsTest::train_;

TEST_F(ClassifierCommandsTest, TrainWritesWeightsSidecarLogAndCurves) {
  EXPECT_EQ(train_["epochs"], 2);
  EXPECT_EQ(train_["train_samples"].get<int>() + train_["val_samples"].get<int>(), 9);
  EXPECT_EQ(train_["test_samples"], 9);
  const double top1 = train_["best_test_top1"];
  EXPECT_GE(top1, 0.0);
  EXPECT_LE(top1, 1.0);
  for (const char* f : {"clf.pt", "clf.json", "clf.last.pt", "clf.last.json", "clf.last.optim.pt",
                        "clf.log.csv", "clf.curves.png"})
    EXPECT_TRUE(fs::exists(dir_->File(f))) << f;
  const nlohmann::json side = nlohmann::json::parse(Slurp(dir_->File("clf.json")));
  EXPECT_EQ(side["format"], "dsag-classifier");
  EXPECT_EQ(side["arch"], "ctrgcn-lite");
  EXPECT_EQ(side["topology"], "smplh52");
  EXPECT_EQ(side["classes"].size(), 3u);
  EXPECT_EQ(side["classes"][2]["source_id"], 58);
  EXPECT_EQ(side["transform"]["center_joint_name"], "spine1");
  EXPECT_EQ(side["results"]["log"].size(), 2u);
  EXPECT_TRUE(side["results"].contains("best_test_top1"));
  EXPECT_EQ(Slurp(dir_->File("clf.log.csv")).substr(0, 6), "epoch,");
  EXPECT_EQ(Slurp(dir_->File("clf.curves.png")).substr(1, 3), "PNG");
}

TEST_F(ClassifierCommandsTest, EvalPrintsOneJsonObjectAndWritesTheConfusion) {
  const CommandResult r = RunDsag({"classifier", "eval", "--data", data_, "--split", "xsub:test",
                                   "--model", dir_->File("clf.pt"), "--out", dir_->File("eval"), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["n"], 9);
  EXPECT_GE(j["top5"].get<double>(), j["top1"].get<double>());
  EXPECT_DOUBLE_EQ(j["top5"].get<double>(), 1.0);  // 3 classes
  EXPECT_DOUBLE_EQ(j["top1"].get<double>(), train_["best_test_top1"].get<double>());
  const std::string confusion = Slurp(dir_->File("eval/confusion.csv"));
  EXPECT_EQ(std::count(confusion.begin(), confusion.end(), '\n'), 4);
  EXPECT_TRUE(fs::exists(dir_->File("eval/per_class.png")));
}

TEST_F(ClassifierCommandsTest, AFileWithoutSplitsIsEvaluatedWholeUnlessASplitIsNamed) {
  // A generated set carries no splits: the default test part means all of it.
  core::Dataset d = TinyDataset(6, 40);
  d.class_source_ids = {1, 2, 58};
  for (auto& q : d.sequences) q.splits.clear();
  const std::string path = dir_->File("nosplit.h5");
  formats::WriteDataset(path, d);
  const CommandResult r = RunDsag({"classifier", "eval", "--data", path, "--model", dir_->File("clf.pt"), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["n"], static_cast<int>(d.sequences.size()));
  EXPECT_NE(r.err.find("has no splits"), std::string::npos) << r.err;
  // Naming one is still checked.
  const CommandResult named = RunDsag({"classifier", "eval", "--data", path, "--split", "xsub:test", "--model",
                                       dir_->File("clf.pt"), "--json"});
  EXPECT_EQ(named.exit_code, 1);
  EXPECT_NE(named.err.find("the file has no split"), std::string::npos) << named.err;
}

TEST_F(ClassifierCommandsTest, FeaturesAreDeterministicAndShapedNByC) {
  for (const char* name : {"f1.npy", "f2.npy"}) {
    const CommandResult r = RunDsag({"classifier", "features", "--data", data_, "--split", "all",
                                     "--model", dir_->File("clf.pt"), "--out", dir_->File(name),
                                     "--logits", dir_->File(std::string("l") + name)});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const formats::NpyArray f = formats::ReadNpy(dir_->File("f1.npy"));
  EXPECT_EQ(f.shape, (std::vector<int64_t>{18, 64}));
  EXPECT_EQ(formats::ReadNpy(dir_->File("lf1.npy")).shape, (std::vector<int64_t>{18, 3}));
  EXPECT_EQ(Slurp(dir_->File("f1.npy")), Slurp(dir_->File("f2.npy")));
}

TEST_F(ClassifierCommandsTest, NumpyFormsGiveTheFeaturesOfTheSameSequencesInADataset) {
  // The test split as one .npz, padded to the longest with lengths: the
  // features equal the dataset's, and eval reads labels as the classifier's classes.
  const core::Dataset d = formats::ReadDataset(data_);
  int T = 0;
  for (const auto& s : d.sequences) T = std::max(T, s.num_frames);
  const int J = d.skeleton.num_joints();
  std::vector<float> joints;
  std::vector<int64_t> labels, lengths;
  for (const auto& s : d.sequences) {
    if (s.splits.at("cross_subject") != 1) continue;
    for (int t = 0; t < T; ++t)
      for (int k = 0; k < J * 3; ++k)
        joints.push_back(t < s.num_frames ? s.actors[0].joints[t * J * 3 + k] : 0.0f);
    labels.push_back(s.label);
    lengths.push_back(s.num_frames);
  }
  // Class 2 has two actors in the dataset: keep only one-actor classes.
  std::vector<float> j1;
  std::vector<int64_t> l1, n1;
  for (size_t i = 0; i < labels.size(); ++i)
    if (labels[i] != 2) {
      j1.insert(j1.end(), joints.begin() + i * T * J * 3, joints.begin() + (i + 1) * T * J * 3);
      l1.push_back(labels[i]);
      n1.push_back(lengths[i]);
    }
  const int64_t n = static_cast<int64_t>(l1.size());
  formats::NpzArchive a;
  a["joints"] = formats::NpyArray::FromFloat({n, T, J, 3}, j1);
  a["labels"] = formats::NpyArray::FromInt64({n}, l1);
  a["lengths"] = formats::NpyArray::FromInt64({n}, n1);
  formats::WriteNpz(dir_->File("test.npz"), a, true);
  ASSERT_EQ(RunDsag({"classifier", "features", "--data", dir_->File("test.npz"), "--model",
                     dir_->File("clf.pt"), "--out", dir_->File("fn.npy")})
                .exit_code,
            0);
  ASSERT_EQ(RunDsag({"classifier", "features", "--data", data_, "--split", "xsub:test", "--model",
                     dir_->File("clf.pt"), "--out", dir_->File("fd.npy")})
                .exit_code,
            0);
  const std::vector<float> fn = formats::ReadNpy(dir_->File("fn.npy")).ToFloat();
  const std::vector<float> fd = formats::ReadNpy(dir_->File("fd.npy")).ToFloat();
  ASSERT_EQ(fn.size(), static_cast<size_t>(n) * 64);
  // Dataset rows in file order; the one-actor rows are the first n (classes 0, 1 come first).
  for (size_t k = 0; k < fn.size(); ++k) ASSERT_EQ(fn[k], fd[k]) << k;
  const CommandResult e = RunDsag({"classifier", "eval", "--data", dir_->File("test.npz"),
                                   "--model", dir_->File("clf.pt"), "--json"});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_EQ(nlohmann::json::parse(e.out)["n"], n);
  const CommandResult split = RunDsag({"classifier", "eval", "--data", dir_->File("test.npz"),
                                       "--split", "xsub", "--model", dir_->File("clf.pt")});
  EXPECT_EQ(split.exit_code, 1);
  EXPECT_NE(split.err.find("no splits"), std::string::npos) << split.err;
}

TEST_F(ClassifierCommandsTest, ExportAndImportRoundTripAndImportChecksTheClasses) {
  const CommandResult e = RunDsag({"classifier", "export", dir_->File("clf.pt"), "--out", dir_->File("sd.pt")});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  const auto tensors = formats::ReadTorchStateDict(dir_->File("sd.pt"));
  bool fc = false;
  for (const auto& t : tensors)
    if (t.name == "fc.weight") fc = t.shape == std::vector<int64_t>{3, 64};
  EXPECT_TRUE(fc);
  // Rows are source ids 1, 2, 3: class 58 of data.h5 has no row.
  const CommandResult bad = RunDsag({"classifier", "import", "--pytorch", dir_->File("sd.pt"), "--arch",
                                     "ctrgcn-lite", "--topology", "smplh52", "--classes-from", data_,
                                     "--out", dir_->File("imp.pt")});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("'shake hands' (source id 58) has no row"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(dir_->File("imp.pt")));
  const std::string ids123 = WriteData(*dir_, "ids123.h5", {1, 2, 3});
  // The state_dict carries the weights, not dsag's input transform: export
  // names the flags an import needs, and without them the features differ.
  EXPECT_NE(e.out.find("dsag classifier import --face-front --hands-from-wrist"), std::string::npos) << e.out;
  const CommandResult plain = RunDsag({"classifier", "import", "--pytorch", dir_->File("sd.pt"), "--arch",
                                       "ctrgcn-lite", "--topology", "smplh52", "--classes-from", ids123,
                                       "--out", dir_->File("plain.pt")});
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const CommandResult ok = RunDsag({"classifier", "import", "--pytorch", dir_->File("sd.pt"), "--arch",
                                    "ctrgcn-lite", "--topology", "smplh52", "--classes-from", ids123,
                                    "--out", dir_->File("imp.pt"), "--face-front", "--hands-from-wrist"});
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const CommandResult fp = RunDsag({"classifier", "features", "--data", ids123, "--split", "all",
                                    "--model", dir_->File("plain.pt"), "--out", dir_->File("fp.npy")});
  ASSERT_EQ(fp.exit_code, 0) << fp.err;
  const CommandResult f = RunDsag({"classifier", "features", "--data", ids123, "--split", "all",
                                   "--model", dir_->File("imp.pt"), "--out", dir_->File("fi.npy")});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const CommandResult g = RunDsag({"classifier", "features", "--data", data_, "--split", "all",
                                   "--model", dir_->File("clf.pt"), "--out", dir_->File("fo.npy")});
  ASSERT_EQ(g.exit_code, 0) << g.err;
  EXPECT_EQ(formats::ReadNpy(dir_->File("fi.npy")).ToFloat(), formats::ReadNpy(dir_->File("fo.npy")).ToFloat());
  EXPECT_NE(formats::ReadNpy(dir_->File("fp.npy")).ToFloat(), formats::ReadNpy(dir_->File("fo.npy")).ToFloat());
}

TEST_F(ClassifierCommandsTest, A2mGruTrainsEvaluatesAndItsWeightsImport) {
  const CommandResult d = RunDsag({"classifier", "describe", "--arch", "a2m-gru", "--topology", "smpl24",
                                   "--num-classes", "12", "--json"});
  ASSERT_EQ(d.exit_code, 0) << d.err;
  const nlohmann::json dj = nlohmann::json::parse(d.out);
  EXPECT_EQ(dj["parameters"], 180882);  // action2motion's HumanAct12 evaluator
  EXPECT_EQ(dj["features"], 30);
  EXPECT_EQ(dj["gru_input"], 72);

  const CommandResult t = RunDsag({"classifier", "train", "--data", data_, "--split", "xsub", "--arch",
                                   "a2m-gru", "--epochs", "2", "--set", "batch_size=4", "--out",
                                   dir_->File("gru.pt"), "--json", "--threads", "2"});
  ASSERT_EQ(t.exit_code, 0) << t.err;
  const nlohmann::json side = nlohmann::json::parse(Slurp(dir_->File("gru.json")));
  EXPECT_EQ(side["arch"], "a2m-gru");
  EXPECT_EQ(side["features"], 30);
  EXPECT_EQ(side["hidden_init"], "randn");
  EXPECT_EQ(side["num_person"], 1);
  EXPECT_EQ(side["transform"]["consecutive"], true);
  EXPECT_EQ(side["transform"]["window"], 60);
  EXPECT_EQ(side["transform"]["center_joint_name"], "pelvis");
  const CommandResult e = RunDsag({"classifier", "eval", "--data", data_, "--split", "xsub:test",
                                   "--model", dir_->File("gru.pt"), "--json"});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_EQ(nlohmann::json::parse(e.out)["n"], 9);
  const CommandResult f = RunDsag({"classifier", "features", "--data", data_, "--split", "all", "--model",
                                   dir_->File("gru.pt"), "--out", dir_->File("gru_f.npy")});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const formats::NpyArray feats = formats::ReadNpy(dir_->File("gru_f.npy"));
  EXPECT_EQ(feats.shape, (std::vector<int64_t>{18, 30}));
  for (float v : feats.ToFloat()) ASSERT_LE(std::abs(v), 1.0f);  // tanh

  // Its state_dict goes out and back in; the shape is read off the weights.
  ASSERT_EQ(RunDsag({"classifier", "export", dir_->File("gru.pt"), "--out", dir_->File("gru_sd.pt")}).exit_code, 0);
  const std::string ids123 = WriteData(*dir_, "gru_ids123.h5", {1, 2, 3});
  const CommandResult wrong = RunDsag({"classifier", "import", "--pytorch", dir_->File("gru_sd.pt"), "--arch",
                                       "a2m-gru", "--topology", "smpl24", "--classes-from", ids123, "--out",
                                       dir_->File("gru_imp.pt")});
  EXPECT_EQ(wrong.exit_code, 1);
  EXPECT_NE(wrong.err.find("is --topology right?"), std::string::npos) << wrong.err;
  EXPECT_FALSE(fs::exists(dir_->File("gru_imp.pt")));
  const CommandResult imp = RunDsag({"classifier", "import", "--pytorch", dir_->File("gru_sd.pt"), "--arch",
                                     "a2m-gru", "--topology", "smplh52", "--classes-from", ids123, "--out",
                                     dir_->File("gru_imp.pt"), "--face-front", "--hands-from-wrist"});
  ASSERT_EQ(imp.exit_code, 0) << imp.err;
  // --classifier, `metrics score`'s name, names the model here too.
  const CommandResult fi = RunDsag({"classifier", "features", "--data", ids123, "--split", "all",
                                    "--classifier", dir_->File("gru_imp.pt"), "--out", dir_->File("gru_fi.npy")});
  ASSERT_EQ(fi.exit_code, 0) << fi.err;
  EXPECT_EQ(formats::ReadNpy(dir_->File("gru_fi.npy")).ToFloat(), feats.ToFloat());
}

#ifdef DSAG_WITH_GLOO
TEST_F(ClassifierCommandsTest, TwoRanksUnderSlurmsEnvironmentTrainOneClassifier) {
  const int port = FreePort();
  ASSERT_GT(port, 0);
  const std::string out = dir_->File("ddp.pt");
  const std::string train = "'" DSAG_BINARY_PATH "' classifier train --data '" + data_ +
                            "' --split xsub --epochs 2 --set batch_size=2 --threads 1 --out '" + out + "' -q";
  // srun's variables, the master from the node list.
  const std::string env = "SLURM_NTASKS=2 SLURM_JOB_NODELIST=localhost MASTER_PORT=" + std::to_string(port);
  std::string text;
  ASSERT_EQ(RunShell(env + " SLURM_PROCID=1 " + train + " > '" + dir_->File("c1.out") + "' 2>&1 & " + env +
                         " SLURM_PROCID=0 " + train + " --json > '" + dir_->File("c0.out") +
                         "'; a=$?; wait $!; b=$?; echo \"ranks $a $b\"",
                     &text),
            0)
      << text;
  EXPECT_NE(text.find("ranks 0 0"), std::string::npos) << text << Slurp(dir_->File("c1.out"));
  const auto j = nlohmann::json::parse(Slurp(dir_->File("c0.out")));
  EXPECT_EQ(j["ranks"], 2);
  EXPECT_GE(j["best_test_top1"].get<double>(), 0.0);
  EXPECT_EQ(Slurp(dir_->File("c1.out")), "");
  const auto side = nlohmann::json::parse(Slurp(dir_->File("ddp.json")));
  EXPECT_EQ(side["training"]["ranks"], 2);
  EXPECT_EQ(side["training"]["launcher"], "slurm");
  // The weights evaluate like any classifier's.
  const CommandResult e = RunDsag({"classifier", "eval", "--data", data_, "--model", out, "--json"});
  EXPECT_EQ(e.exit_code, 0) << e.err;
}
#endif

TEST_F(ClassifierCommandsTest, ResumeEndsWithTheWeightsOfAnUninterruptedRun) {
  const auto train = [&](const std::string& out, const std::string& epochs, bool resume) {
    std::vector<std::string> args = {"classifier", "train", "--data", data_, "--split", "xsub",
                                     "--epochs", epochs, "--set", "batch_size=4", "--out", out,
                                     "--threads", "2"};
    if (resume) args.push_back("--resume");
    const CommandResult r = RunDsag(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
  };
  train(dir_->File("full.pt"), "3", false);
  train(dir_->File("part.pt"), "2", false);
  train(dir_->File("part.pt"), "3", true);
  EXPECT_EQ(Slurp(dir_->File("full.last.pt")), Slurp(dir_->File("part.last.pt")));
  EXPECT_EQ(Slurp(dir_->File("full.pt")), Slurp(dir_->File("part.pt")));
}

TEST_F(ClassifierCommandsTest, UserMistakesAreClearErrors) {
  const CommandResult test_split = RunDsag({"classifier", "train", "--data", data_, "--split", "xsub:test",
                                            "--out", dir_->File("x.pt")});
  EXPECT_EQ(test_split.exit_code, 1);
  EXPECT_NE(test_split.err.find("never on a test split"), std::string::npos) << test_split.err;
  const CommandResult bad_split = RunDsag({"classifier", "eval", "--data", data_, "--split", "xview",
                                           "--model", dir_->File("clf.pt")});
  EXPECT_EQ(bad_split.exit_code, 1);
  EXPECT_NE(bad_split.err.find("split 'cross_view'; the file has cross_subject"), std::string::npos)
      << bad_split.err;
  fs::copy_file(dir_->File("clf.pt"), dir_->File("lonely.pt"));
  const CommandResult no_sidecar = RunDsag({"classifier", "eval", "--data", data_, "--model", dir_->File("lonely.pt")});
  EXPECT_EQ(no_sidecar.exit_code, 1);
  EXPECT_NE(no_sidecar.err.find("lonely.json"), std::string::npos) << no_sidecar.err;
  const CommandResult ext = RunDsag({"classifier", "train", "--data", data_, "--out", dir_->File("clf.bin")});
  EXPECT_EQ(ext.exit_code, 1);
  EXPECT_NE(ext.err.find("NAME.pt"), std::string::npos) << ext.err;
}

TEST(ClassifierDescribeTest, PrintsTheReferenceParameterCount) {
  const CommandResult r = RunDsag({"classifier", "describe", "--arch", "ctrgcn", "--topology", "ntu25",
                                   "--num-classes", "120", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["parameters"], 1462092);
}

TEST(FrontEndTest, ListsEveryCommandAndLinksNeitherTorchNorOpenCv) {
  const CommandResult r = RunDsag({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* c : {"classifier", "render", "version", "metrics", "inspect"})
    EXPECT_NE(r.out.find(std::string("  ") + c + " "), std::string::npos) << c;
  // The front end links only the C++ runtime; dsag-core, which runs inspect,
  // validate, prep and metrics, links neither libtorch nor OpenCV.
  const std::string front = DSAG_BINARY_PATH;
  const std::string core = (fs::path(front).parent_path() / "dsag-core").string();
  ASSERT_TRUE(fs::exists(core)) << core;
  const auto needs = [](const std::string& binary, const std::string& pattern) {
    const std::string cmd = "objdump -p '" + binary + "' | grep NEEDED | grep -Ei '" + pattern + "' > /dev/null";
    return std::system(cmd.c_str()) == 0;
  };
  EXPECT_FALSE(needs(front, "hdf5|ceres|tbb|torch|opencv"));
  EXPECT_TRUE(needs(front, "libstdc"));
  EXPECT_FALSE(needs(core, "torch|opencv|c10")) << "dsag-core links libtorch or OpenCV";
  EXPECT_TRUE(needs(core, "hdf5"));
  // A companion's command through the front end.
  const CommandResult v = RunDsag({"version", "--json"});
  ASSERT_EQ(v.exit_code, 0) << v.err;
  EXPECT_TRUE(nlohmann::json::parse(v.out).contains("libtorch"));
}

}  // namespace
}  // namespace dsag::testing
