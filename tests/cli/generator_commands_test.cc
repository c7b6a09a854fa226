// dsag train | generate | export-model as a user runs them: outputs opened
// with h5py and torch.load, and the inputs a user gets wrong.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <nlohmann/json.hpp>

#include "formats/dataset.h"
#include "formats/split.h"
#include "formats/torch_state_dict.h"
#include "tests/cli/run_dsag.h"
#include "tests/cli/tiny_dataset.h"

namespace dsag::testing {
namespace {

namespace fs = std::filesystem;

class GeneratorCommands : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    data_ = dir_->File("tiny.h5");
    core::Dataset d = TinyDataset(4, 24);
    for (auto& q : d.sequences) q.splits = {{"cross_subject", q.splits.at("xsub")}};
    formats::WriteDataset(data_, d);
    const auto r = RunDsag({"train", "--data", data_, "--split", "xsub", "--config", "tiny", "--epochs", "2",
                            "--set", "batch_size=4", "--out", dir_->File("run"), "--json", "-q"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    report_ = new nlohmann::json(nlohmann::json::parse(r.out));
  }
  static void TearDownTestSuite() {
    delete report_;
    delete dir_;
  }
  static TempDir* dir_;
  static std::string data_;
  static nlohmann::json* report_;
};
TempDir* GeneratorCommands::dir_ = nullptr;
std::string GeneratorCommands::data_;
nlohmann::json* GeneratorCommands::report_ = nullptr;

TEST_F(GeneratorCommands, TrainWritesTheRunFolder) {
  const auto& j = *report_;
  EXPECT_EQ(j["epochs"], 2);
  EXPECT_EQ(j["samples"], 6);  // the xsub training part of 3 classes x 4
  for (const char* f : {"last.pt", "last.json", "last.optim.pt", "train.csv", "loss.png"})
    EXPECT_GT(fs::file_size(dir_->File(std::string("run/") + f)), 100u) << f;
  std::ifstream csv(dir_->File("run/train.csv"));
  std::string header, row;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("epoch,lr,loss,3d,3d_hand,6d,", 0), 0u) << header;
  int rows = 0;
  while (std::getline(csv, row)) ++rows;
  EXPECT_EQ(rows, 2);
  // A run folder is not overwritten without --resume, and a test part is refused.
  auto r = RunDsag({"train", "--data", data_, "--config", "tiny", "--out", dir_->File("run"), "-q"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--resume"), std::string::npos) << r.err;
  r = RunDsag({"train", "--data", data_, "--split", "xsub:test", "--config", "tiny", "--out", dir_->File("t"), "-q"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("never on a test split"), std::string::npos) << r.err;
  r = RunDsag({"train", "--data", data_, "--config", "nosuch", "--out", dir_->File("t"), "-q"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("ntu_xpose"), std::string::npos) << r.err;
  r = RunDsag({"train", "--data", data_, "--config", "tiny", "--set", "frames=30", "--out", dir_->File("t"), "-q"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("multiple of 16"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_->File("t/last.pt")));
  // --resume to more epochs continues the log.
  r = RunDsag({"train", "--data", data_, "--split", "xsub", "--config", "tiny", "--epochs", "1", "--set",
               "batch_size=4", "--out", dir_->File("run2"), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunDsag({"train", "--data", data_, "--split", "xsub", "--config", "tiny", "--epochs", "3", "--set",
               "batch_size=4", "--out", dir_->File("run2"), "--resume", "--json", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["epochs"], 3);
  // The same data and config to 3 epochs in one go: the same weights.
  r = RunDsag({"train", "--data", data_, "--split", "xsub", "--config", "tiny", "--epochs", "3", "--set",
               "batch_size=4", "--out", dir_->File("run3"), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto a = formats::ReadTorchStateDict(dir_->File("run2/last.pt"));
  const auto b = formats::ReadTorchStateDict(dir_->File("run3/last.pt"));
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) EXPECT_EQ(a[k].bytes, b[k].bytes) << a[k].name;
  // And the same log: every column of train.csv but the two timings, the
  // resumed epochs' loss terms under the same names as the first epoch's.
  const auto csv_without_timings = [](const std::string& path) {
    std::ifstream in(path);
    std::vector<std::string> rows;
    for (std::string line; std::getline(in, line);) rows.push_back(line.substr(0, line.rfind(',', line.rfind(',') - 1)));
    return rows;
  };
  const std::vector<std::string> resumed = csv_without_timings(dir_->File("run2/train.csv"));
  EXPECT_EQ(resumed.size(), 4u);
  EXPECT_EQ(resumed, csv_without_timings(dir_->File("run3/train.csv")));
  // A resume with another config is refused.
  r = RunDsag({"train", "--data", data_, "--split", "xsub", "--config", "tiny", "--epochs", "4", "--set",
               "batch_size=8", "--out", dir_->File("run2"), "--resume", "-q"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("another config (batch_size: 4 vs 8 differs"), std::string::npos) << r.err;
}

TEST_F(GeneratorCommands, LengthsLikeGiveEachSequenceItsCounterpartsLength) {
  // The test split's lengths, by class in the split's order (what --like
  // generates: one sequence per real one, sorted by class).
  const core::Dataset real = formats::ReadDataset(data_);
  const formats::SplitSelector s = formats::ParseSplit("xsub:test");
  std::vector<std::pair<int, int>> want;  // (label, frames)
  for (int64_t i : formats::SelectSplit(real.sequences, s.name, s.part, data_))
    want.emplace_back(real.sequences[i].label, real.sequences[i].num_frames);
  std::stable_sort(want.begin(), want.end(), [](auto& a, auto& b) { return a.first < b.first; });
  const std::string gen = dir_->File("like_lengths.h5");
  auto r = RunDsag({"generate", "--checkpoint", dir_->File("run/last.pt"), "--out", gen, "--like", data_,
                    "--split", "xsub:test", "--lengths", "like", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const core::Dataset g = formats::ReadDataset(gen);
  ASSERT_EQ(g.sequences.size(), want.size());
  std::set<int> lengths;
  for (size_t k = 0; k < want.size(); ++k) {
    EXPECT_EQ(g.sequences[k].label, want[k].first) << k;
    EXPECT_EQ(g.sequences[k].num_frames, want[k].second) << k;
    EXPECT_EQ(g.sequences[k].actors[0].joints.size(), static_cast<size_t>(want[k].second) * 52 * 3) << k;
    lengths.insert(want[k].second);
  }
  EXPECT_GE(lengths.size(), 2u);  // the split's lengths differ, so the copy is not a coincidence
  EXPECT_TRUE(formats::ValidateDataset(gen).ok);
  std::string out;
  ASSERT_EQ(RunShell("'" DSAG_PYTHON "' -c \"import h5py; f = h5py.File('" + gen +
                         "', 'r'); print('lengths: like' in f.attrs['config'])\"",
                     &out),
            0)
      << out;
  EXPECT_NE(out.find("True"), std::string::npos) << out;
  // Without --like there is nothing to copy; an unknown policy is refused.
  r = RunDsag({"generate", "--checkpoint", dir_->File("run/last.pt"), "--out", dir_->File("x.h5"), "--per-class",
               "1", "--lengths", "like"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--like"), std::string::npos) << r.err;
  r = RunDsag({"generate", "--checkpoint", dir_->File("run/last.pt"), "--out", dir_->File("x.h5"), "--like", data_,
               "--lengths", "real"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_FALSE(fs::exists(dir_->File("x.h5")));
}

TEST_F(GeneratorCommands, GenerateWritesAGeneratedSetThatScores) {
  const std::string gen = dir_->File("gen.h5");
  auto r = RunDsag({"generate", "--checkpoint", dir_->File("run/last.pt"), "--out", gen, "--like", data_,
                    "--split", "xsub:test", "--seed", "3", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["sequences"], 6);
  EXPECT_TRUE(formats::ValidateDataset(gen).ok);
  std::string out;
  ASSERT_EQ(RunShell("'" DSAG_PYTHON "' -c \"import h5py, numpy as np; f = h5py.File('" + gen +
                         "', 'r'); print(f.attrs['source'], len(f['sequences/name']), "
                         "np.isfinite(f['frames/joints'][:]).all(), "
                         "sorted(set(f['sequences/num_actors'][:].tolist())))\"",
                     &out),
            0)
      << out;
  EXPECT_NE(out.find("generated 6 True [1, 2]"), std::string::npos) << out;
  // Same seed, same sequences.
  const std::string again = dir_->File("gen2.h5");
  ASSERT_EQ(RunDsag({"generate", "--checkpoint", dir_->File("run/last.pt"), "--out", again, "--like", data_,
                     "--split", "xsub:test", "--seed", "3", "-q"})
                .exit_code,
            0);
  const core::Dataset a = formats::ReadDataset(gen), b = formats::ReadDataset(again);
  ASSERT_EQ(a.sequences.size(), b.sequences.size());
  for (size_t k = 0; k < a.sequences.size(); ++k)
    EXPECT_EQ(a.sequences[k].actors[0].joints, b.sequences[k].actors[0].joints);
  // Per class, a chosen class by source id.
  r = RunDsag({"generate", "--checkpoint", dir_->File("run/last.pt"), "--out", dir_->File("g3.h5"),
               "--per-class", "2", "--classes", "58", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["sequences"], 2);
  // What a user gets wrong.
  r = RunDsag({"generate", "--checkpoint", dir_->File("run/last.pt"), "--out", dir_->File("x.h5")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--per-class"), std::string::npos) << r.err;
  r = RunDsag({"generate", "--checkpoint", dir_->File("run/last.pt"), "--out", dir_->File("run/last.pt"),
               "--per-class", "1"});
  EXPECT_EQ(r.exit_code, 1);
  r = RunDsag({"generate", "--checkpoint", dir_->File("run/last.pt"), "--out", dir_->File("x.h5"),
               "--per-class", "1", "--classes", "nosuch"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("nosuch"), std::string::npos) << r.err;
  r = RunDsag({"generate", "--checkpoint", dir_->File("nothing.pt"), "--out", dir_->File("x.h5"), "--per-class", "1"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("nothing.json"), std::string::npos) << r.err;
}

TEST_F(GeneratorCommands, ReplicationsAreIndependentSetsThatTheScoreDrawsOneByOne) {
  const std::string gen = dir_->File("gen_r3.h5"), one = dir_->File("gen_r1.h5");
  auto r = RunDsag({"generate", "--checkpoint", dir_->File("run/last.pt"), "--out", gen, "--per-class", "2",
                    "--replications", "3", "--seed", "5", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["sequences"], 18);  // 3 classes x 2 x 3 replications
  EXPECT_EQ(j["replications"], 3);
  std::string out;
  ASSERT_EQ(RunShell("'" DSAG_PYTHON "' -c \"import h5py; f = h5py.File('" + gen +
                         "', 'r'); print(f['sequences/replication'][:].tolist(), "
                         "f['sequences/name'][0].decode(), 'replications: 3' in f.attrs['config'])\"",
                     &out),
            0)
      << out;
  EXPECT_NE(out.find("[1, 1, 1, 1, 1, 1, 2, 2, 2, 2, 2, 2, 3, 3, 3, 3, 3, 3] r01_gen"), std::string::npos) << out;
  EXPECT_NE(out.find("True"), std::string::npos) << out;
  // Replication 1 is the set a run without --replications writes.
  ASSERT_EQ(RunDsag({"generate", "--checkpoint", dir_->File("run/last.pt"), "--out", one, "--per-class", "2",
                     "--seed", "5", "-q"})
                .exit_code,
            0);
  const core::Dataset a = formats::ReadDataset(gen), b = formats::ReadDataset(one);
  ASSERT_EQ(b.sequences.size(), 6u);
  for (size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(a.sequences[k].actors[0].joints, b.sequences[k].actors[0].joints) << k;
    EXPECT_EQ(a.sequences[k].name, "r01_" + b.sequences[k].name);
    EXPECT_EQ(b.sequences[k].replication, -1);
  }
  EXPECT_NE(a.sequences[6].actors[0].joints, a.sequences[0].actors[0].joints);
  // metrics score takes R from the set and draws replication r from set r.
  r = RunDsag({"metrics", "score", "--real", data_, "--split", "xsub:test", "--generated", gen, "--out",
               dir_->File("score_r3"), "--per-class", "2", "--json", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(dir_->File("score_r3/metrics.json"));
  const auto m = nlohmann::json::parse(in);
  EXPECT_EQ(m["protocol"]["generated_replications"], 3);
  EXPECT_EQ(m["replications"].size(), 3u);
  EXPECT_EQ(m["summary"]["mmd_a"]["count"], 3);
  r = RunDsag({"metrics", "score", "--real", data_, "--split", "xsub:test", "--generated", gen, "--out",
               dir_->File("score_r20"), "--repeats", "20", "-q"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--repeats 3"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_->File("score_r20/metrics.json")));
  r = RunDsag({"generate", "--checkpoint", dir_->File("run/last.pt"), "--out", dir_->File("x.h5"), "--per-class",
               "1", "--replications", "0"});
  EXPECT_EQ(r.exit_code, 1);
}

#ifdef DSAG_WITH_GLOO
TEST_F(GeneratorCommands, TwoRanksUnderTorchrunsEnvironmentTrainOneRun) {
  const int port = FreePort();
  ASSERT_GT(port, 0);
  const std::string run = dir_->File("ddp"), bin = DSAG_BINARY_PATH;
  const auto train_into = [&](const std::string& folder) {
    return "'" + bin + "' train --data '" + data_ +
           "' --split xsub --config tiny --epochs 2 --set batch_size=2 --out '" + folder + "' -q";
  };
  const std::string train = train_into(run);
  // Both ranks with torchrun's variables; rank 1 in the background.
  const std::string env = "MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(port) + " WORLD_SIZE=2 LOCAL_RANK=0";
  std::string out;
  const int rc = RunShell(env + " RANK=1 " + train + " > '" + dir_->File("rank1.out") + "' 2>&1 & " + env +
                              " RANK=0 " + train + " --json > '" + dir_->File("rank0.out") +
                              "'; a=$?; wait $!; b=$?; echo \"ranks $a $b\"",
                          &out);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("ranks 0 0"), std::string::npos) << out << Slurp(dir_->File("rank1.out"));
  const auto j = nlohmann::json::parse(Slurp(dir_->File("rank0.out")));
  EXPECT_EQ(j["ranks"], 2);
  EXPECT_EQ(j["epochs"], 2);
  EXPECT_EQ(Slurp(dir_->File("rank1.out")), "");  // rank 0 alone reports and writes
  const auto side = nlohmann::json::parse(Slurp(run + "/last.json"));
  EXPECT_EQ(side["training"]["ranks"], 2);
  EXPECT_EQ(side["training"]["launcher"], "torchrun");
  // Streamed (--memory-mb 0: every batch read from --data on each rank):
  // the same weights.
  const std::string streamed = dir_->File("ddp_streamed");
  const int port2 = FreePort();
  ASSERT_GT(port2, 0);
  const std::string env2 = "MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(port2) + " WORLD_SIZE=2 LOCAL_RANK=0";
  const std::string train2 = train_into(streamed) + " --memory-mb 0";
  ASSERT_EQ(RunShell(env2 + " RANK=1 " + train2 + " & " + env2 + " RANK=0 " + train2 +
                         "; a=$?; wait $!; b=$?; echo \"ranks $a $b\"",
                     &out),
            0)
      << out;
  EXPECT_NE(out.find("ranks 0 0"), std::string::npos) << out;
  const auto resident_weights = formats::ReadTorchStateDict(run + "/last.pt");
  const auto streamed_weights = formats::ReadTorchStateDict(streamed + "/last.pt");
  ASSERT_EQ(resident_weights.size(), streamed_weights.size());
  for (size_t k = 0; k < resident_weights.size(); ++k)
    EXPECT_EQ(resident_weights[k].bytes, streamed_weights[k].bytes) << resident_weights[k].name;
  // Rank 0's checkpoint is a run like any other: it generates.
  const auto g = RunDsag({"generate", "--checkpoint", run + "/last.pt", "--out", dir_->File("ddp_gen.h5"),
                          "--per-class", "1", "-q"});
  EXPECT_EQ(g.exit_code, 0) << g.err;
  // A rank whose peers never come gives up with the address, after the timeout.
  const auto lone = RunShell("DSAG_RENDEZVOUS_TIMEOUT=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" +
                                 std::to_string(FreePort()) + " WORLD_SIZE=2 RANK=0 " + train_into(run + "2"),
                             &out);
  EXPECT_EQ(lone, 2) << out;
  EXPECT_NE(out.find("rendezvous"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(run + "2/last.pt"));
}
#endif

TEST_F(GeneratorCommands, ExportedWeightsLoadInPyTorchAndStartARun) {
  const std::string sd = dir_->File("sd.pt");
  ASSERT_EQ(RunDsag({"export-model", dir_->File("run/last.pt"), "--out", sd, "-q"}).exit_code, 0);
  std::string out;
  ASSERT_EQ(RunShell("'" DSAG_PYTHON "' -c \"import torch; sd = torch.load('" + sd +
                         "'); print(len(sd), sd['z_pre'].shape[1])\"",
                     &out),
            0)
      << out;
  EXPECT_NE(out.find("835 6"), std::string::npos) << out;  // K = 3 classes: 2K rows
  // --init-from with 0 epochs writes those weights back unchanged.
  const auto r = RunDsag({"train", "--data", data_, "--split", "xsub", "--config", "tiny", "--epochs", "0",
                          "--init-from", sd, "--out", dir_->File("init"), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto a = formats::ReadTorchStateDict(sd), b = formats::ReadTorchStateDict(dir_->File("init/last.pt"));
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) EXPECT_EQ(a[k].bytes, b[k].bytes) << a[k].name;
  // A state_dict of another shape is refused, naming the tensor.
  const auto bad = RunDsag({"train", "--data", data_, "--split", "xsub", "--config", "tiny", "--set", "latent=32",
                            "--epochs", "0", "--init-from", sd, "--out", dir_->File("bad"), "-q"});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("misshapen"), std::string::npos) << bad.err;
}

TEST(GeneratorCommandsPlain, PrintModelSizesThePaperNetwork) {
  const auto r = RunDsag({"train", "--config", "ntu_xpose", "--print-model", "--num-classes", "120", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["parameters"], 3559505);
  EXPECT_EQ(j["state_dict_entries"], 835);
  EXPECT_EQ(j["feature"], 768);
}

}  // namespace
}  // namespace dsag::testing
