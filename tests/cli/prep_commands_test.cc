// dsag prep / merge / compare as a user runs them.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <thread>

#include "formats/dataset.h"
#include "tests/cli/run_dsag.h"

namespace dsag::testing {
namespace {

namespace fs = std::filesystem;

std::string Bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

int Entries(const std::string& journal) {
  int n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(journal, ec))
    n += e.path().extension() == ".h5" &&
         e.path().filename().string().find(".tmp-") == std::string::npos;
  return n;
}

class PrepCommandsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    setenv("SOURCE_DATE_EPOCH", "1700000000", 1);
    dir_ = new TempDir();
    const auto r = RunDsag({"synth", "--out", Corpus(), "--format", "expose", "--classes", "20",
                            "--per-class", "1", "--seed", "5", "-q"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    delete dir_;
    unsetenv("SOURCE_DATE_EPOCH");
  }
  static std::string Corpus() { return dir_->File("corpus"); }
  // Per-class 1 films camera 1, replication 1 only: the release rule would
  // reject everything.
  static std::vector<std::string> Prep(const std::string& out) {
    return {"prep", "--in",  Corpus(), "--out", out, "--set", "filters.front_facing.mode=off",
            "-q",   "--json"};
  }
  static TempDir* dir_;
  TempDir scratch_;
};
TempDir* PrepCommandsTest::dir_ = nullptr;

TEST_F(PrepCommandsTest, PrepAndCompareReportWhatTheIssueAsks) {
  const std::string out = scratch_.File("out.h5");
  const auto prep = RunDsag(Prep(out));
  ASSERT_EQ(prep.exit_code, 0) << prep.err;
  const auto p = nlohmann::json::parse(prep.out);
  EXPECT_EQ(p["videos"], 20);
  EXPECT_EQ(p["sequences"], 18);
  EXPECT_EQ(p["rejects_by_reason"]["class_not_kept"], 2);
  EXPECT_GT(p["frames_per_second"].get<double>(), 0.0);

  const auto cmp =
      RunDsag({"compare", "--reference", Corpus() + "/truth.h5", "--candidate", out, "--json"});
  ASSERT_EQ(cmp.exit_code, 0) << cmp.err;
  const auto c = nlohmann::json::parse(cmp.out);
  for (const char* key : {"matched", "missing", "mpjpe_mm", "body_mpjpe_mm", "hand_mpjpe_mm",
                          "accel_error_mm", "finger_off_axis_deg", "actor_assignment_accuracy"})
    EXPECT_TRUE(c.contains(key)) << key;
  EXPECT_EQ(c["matched"], 18);
  EXPECT_EQ(c["missing"], 2);
  EXPECT_LT(c["mpjpe_mm"].get<double>(), 40.0);
  EXPECT_GE(c["actor_assignment_accuracy"].get<double>(), 0.99);
  const auto v = RunDsag({"validate", out});
  EXPECT_EQ(v.exit_code, 0) << v.out << v.err;
}

// One class table per run: prep reads the corpus's manifest.csv and labels as
// truth.h5 does; render --compare pairs the truth with prep's output by name.
TEST_F(PrepCommandsTest, PrepKeepsTheCorpusClassTableAndRenderPairsByName) {
  const std::string out = scratch_.File("out.h5");
  const auto prep = RunDsag(Prep(out));
  ASSERT_EQ(prep.exit_code, 0) << prep.err;
  const formats::DatasetReader truth(Corpus() + "/truth.h5"), ds(out);
  EXPECT_EQ(ds.class_names(), truth.class_names());
  EXPECT_EQ(ds.class_source_ids(), truth.class_source_ids());
  ASSERT_GT(ds.num_sequences(), 10);
  for (const core::Sequence& q : ds.metadata()) {
    const int64_t i = truth.IndexOf(q.name);
    ASSERT_GE(i, 0) << q.name;
    EXPECT_EQ(q.label, truth.metadata()[i].label) << q.name;
  }
  // --manifest none: the folder names and NTU's table.
  const std::string ntu = scratch_.File("ntu.h5");
  std::vector<std::string> args = Prep(ntu);
  args.insert(args.end(), {"--manifest", "none"});
  ASSERT_EQ(RunDsag(args).exit_code, 0);
  const formats::DatasetReader n(ntu);
  EXPECT_EQ(n.class_names().at(0), "drink water");
  EXPECT_NE(n.class_names(), truth.class_names());

  const std::string name = ds.metadata()[0].name;
  const std::string png = scratch_.File("pair.png");
  const auto by_name = RunDsag({"render", "--in", Corpus() + "/truth.h5", "--name", name,
                                "--compare", out, "--out", png, "-q"});
  EXPECT_EQ(by_name.exit_code, 0) << by_name.err;
  EXPECT_TRUE(fs::exists(png));
  // A truth sequence prep rejected has no partner by name: a clear error, or --pair class.
  std::string rejected;
  for (const core::Sequence& q : truth.metadata())
    if (ds.IndexOf(q.name) < 0 && n.IndexOf(q.name) < 0) rejected = q.name;
  ASSERT_FALSE(rejected.empty());
  const auto missing = RunDsag({"render", "--in", Corpus() + "/truth.h5", "--name", rejected,
                                "--compare", out, "--out", scratch_.File("m.png"), "-q"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("--pair class"), std::string::npos) << missing.err;
}

TEST_F(PrepCommandsTest, ExitsOneWhenNothingSurvivesAndStillListsTheRejects) {
  const std::string out = scratch_.File("none.h5");
  // The release rule keeps no sequence of this corpus.
  const auto r = RunDsag({"prep", "--in", Corpus(), "--out", out, "-q"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no sequence survived"), std::string::npos) << r.err;
  const formats::DatasetReader reader(out);
  EXPECT_EQ(reader.num_sequences(), 0);
  int videos = 0;  // Rows of whole videos (others name a file or track of one).
  for (const auto& r : reader.rejects()) videos += r.name.find('/') == std::string::npos;
  EXPECT_EQ(videos, 20);
}

TEST_F(PrepCommandsTest, BadConfigAndUsageAreErrorsBeforeAnyWork) {
  const std::string out = scratch_.File("x.h5");
  auto r = RunDsag({"prep", "--in", Corpus(), "--out", out, "--set", "filters.min_frame=3"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("did you mean 'filters.min_frames'"), std::string::npos) << r.err;
  r = RunDsag({"prep", "--in", Corpus(), "--out", out, "--shard", "3/2"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--shard"), std::string::npos) << r.err;
  r = RunDsag({"prep", "--in", scratch_.File("missing"), "--out", out});
  EXPECT_EQ(r.exit_code, 1);
  r = RunDsag(
      {"prep", "--in", Corpus(), "--out", out, "--set", "filters.front_facing.mode=sideways"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("front_facing.mode"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(PrepCommandsTest, AnEmptyShardIsNoErrorButAnEmptyInputIs) {
  auto args = Prep(scratch_.File("empty_shard.h5"));
  args.insert(args.end(), {"--shard", "25/30"});
  auto r = RunDsag(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("has no video"), std::string::npos) << r.err;
  fs::create_directories(scratch_.File("nothing"));
  r = RunDsag({"prep", "--in", scratch_.File("nothing"), "--out", scratch_.File("n.h5"), "-q"});
  EXPECT_EQ(r.exit_code, 1);
}

TEST_F(PrepCommandsTest, KilledRunResumesToTheSameBytes) {
  // Both runs write the same path: the command line is part of the file.
  const std::string killed = scratch_.File("out.h5");
  auto args = Prep(killed);
  args.insert(args.end(), {"--threads", "1"});
  ASSERT_EQ(RunDsag(args).exit_code, 0);
  const std::string whole = Bytes(killed);
  fs::remove(killed);

  // Start the same run and kill it hard once a few videos are journalled.
  args = Prep(killed);
  args.insert(args.end(), {"--threads", "1"});
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::vector<char*> argv;
    std::string binary = DSAG_BINARY_PATH;
    argv.push_back(binary.data());
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(binary.c_str(), argv.data());
    _exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (Entries(killed + ".journal") < 4 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run finished before it could be killed";
  ASSERT_FALSE(fs::exists(killed));

  args = Prep(killed);
  args.push_back("--resume");
  const auto r = RunDsag(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GE(nlohmann::json::parse(r.out)["resumed"].get<int>(), 4);
  EXPECT_TRUE(Bytes(killed) == whole);
}

TEST_F(PrepCommandsTest, ShardsThenMergeGiveTheSameSequences) {
  std::vector<std::string> shards;
  for (const char* k : {"1/2", "2/2"}) {
    shards.push_back(scratch_.File(std::string("shard") + k[0] + ".h5"));
    auto args = Prep(shards.back());
    args.insert(args.end(), {"--shard", k});
    const auto r = RunDsag(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const std::string merged = scratch_.File("merged.h5"), whole = scratch_.File("whole.h5");
  const auto m = RunDsag({"merge", merged, shards[1], shards[0], "--json"});
  ASSERT_EQ(m.exit_code, 0) << m.err;
  EXPECT_EQ(nlohmann::json::parse(m.out)["sequences"], 18);
  ASSERT_EQ(RunDsag(Prep(whole)).exit_code, 0);
  const formats::DatasetReader a(whole), b(merged);
  ASSERT_EQ(a.num_sequences(), b.num_sequences());
  for (int64_t i = 0; i < a.num_sequences(); ++i) {
    const core::Sequence x = a.ReadSequence(i), y = b.ReadSequence(i);
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.actors[0].joints, y.actors[0].joints);
  }
  EXPECT_EQ(a.rejects().size(), b.rejects().size());
  // The same shard twice, or one shard missing, is refused.
  auto bad = RunDsag({"merge", scratch_.File("bad.h5"), shards[0], shards[0]});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("is shard 1/2 like"), std::string::npos) << bad.err;
  bad = RunDsag({"merge", scratch_.File("bad.h5"), shards[1]});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("shard(s) 1 are missing"), std::string::npos) << bad.err;
  const auto partial = RunDsag({"merge", scratch_.File("part.h5"), shards[1], "--allow-partial"});
  EXPECT_EQ(partial.exit_code, 0) << partial.err;
  // Two files holding the same video are refused whatever their origin.
  bad = RunDsag({"merge", scratch_.File("bad.h5"), merged, whole});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("is also in"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace dsag::testing
