// dsag demo, the README's main job, on a tiny corpus.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/cli/run_dsag.h"

namespace dsag::testing {
namespace {

TEST(DemoTest, QuickRunsTheDataPathAndWritesItsReport) {
  TempDir dir;
  const std::string out = dir.File("demo");
  const auto r = RunDsag(
      {"demo", "--quick", "--out", out, "--classes", "2", "--per-class", "6", "-q", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // stdout is the report and nothing else.
  EXPECT_EQ(nlohmann::json::parse(r.out), nlohmann::json::parse(std::ifstream(out + "/report.json")));
  std::ifstream in(out + "/report.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_TRUE(j["validate"]["ok"].get<bool>());
  EXPECT_EQ(j["synth"]["sequences"], 12);
  // Per class, cameras 1-3 in replications 1 and 2: the release rule keeps
  // (camera 3, replication 1) and (camera 2, replication 2).
  EXPECT_EQ(j["prep"]["sequences"], 4);
  EXPECT_EQ(j["prep"]["rejects_by_reason"]["not_front_facing"], 8);
  EXPECT_EQ(j["compare"]["matched"], 4);
  EXPECT_LT(j["compare"]["mpjpe_mm"].get<double>(), 45.0);
  EXPECT_GE(j["compare"]["actor_assignment_accuracy"].get<double>(), 0.99);
  EXPECT_TRUE(std::filesystem::exists(out + "/dataset.h5"));
  EXPECT_EQ(j["mmd_half_vs_half"]["sequences_per_side"], 6);
  EXPECT_GE(j["mmd_half_vs_half"]["dsag"]["mmd_a"].get<double>(), 0.0);
  // The biased estimator's own floor at this N is reported beside it.
  EXPECT_DOUBLE_EQ(j["mmd_half_vs_half"]["dsag_estimator_floor_2_over_n"].get<double>(), 2.0 / 6);
  for (const auto& f : j["render"]["files"])
    EXPECT_GT(std::filesystem::file_size(f.get<std::string>()), 1000u) << f;
  // A folder that holds something else is refused.
  std::filesystem::create_directories(dir.File("other"));
  std::ofstream(dir.File("other/x")) << "x";
  EXPECT_EQ(
      RunDsag({"demo", "--out", dir.File("other"), "--classes", "2", "--per-class", "2"}).exit_code,
      1);
  EXPECT_FALSE(j.contains("generator"));
}

// The whole chain, with a few epochs: classifier, generator, generated set,
// the score and the real-beside-generated pictures.
TEST(DemoTest, RunsTheWholeChain) {
  TempDir dir;
  const std::string out = dir.File("demo");
  const auto r = RunDsag({"demo", "--out", out, "--classes", "3", "--per-class", "24",
                          "--classifier-epochs", "2", "--generator-epochs", "2", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(out + "/report.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["synth"]["sequences"], 72);
  EXPECT_GT(j["classifier"]["test_samples"].get<int>(), 0);
  EXPECT_EQ(j["generator"]["epochs"], 2);
  // Two epochs leave no candidate off the static-pose plateau: the three
  // restarts and tiny's three more were tried.
  EXPECT_EQ(j["generator"]["restart_candidates"], 6);
  EXPECT_GT(j["generator"]["final_3d_over_static"].get<double>(), 2.0);
  EXPECT_GT(j["generator"]["train_samples"].get<int>(), 0);
  // As many generated sequences as the test split holds.
  EXPECT_EQ(j["generate"]["sequences"], j["classifier"]["test_samples"]);
  for (const char* m : {"mmd_a", "mmd_s", "fid", "accuracy"})
    EXPECT_TRUE(j["score"]["metrics"][m]["mean"].is_number()) << m;
  EXPECT_TRUE(std::filesystem::exists(out + "/score/metrics.md"));
  EXPECT_TRUE(std::filesystem::exists(out + "/generator/last.pt"));
  EXPECT_GT(std::filesystem::file_size(out + "/generator/loss.png"), 1000u);
  EXPECT_TRUE(std::filesystem::exists(out + "/generator/train.csv"));
  int pictures = 0;
  for (const auto& f : j["render"]["files"])
    pictures += f.get<std::string>().find("real_vs_generated_") != std::string::npos;
  EXPECT_EQ(pictures, 3);
  EXPECT_NE(r.out.find("| MMD-A"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("metrics: "), std::string::npos);
}

}  // namespace
}  // namespace dsag::testing
