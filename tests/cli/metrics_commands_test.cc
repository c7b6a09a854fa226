// dsag metrics mmd | fid | diversity as a user runs them on .npy files.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "formats/npy.h"
#include "tests/cli/run_dsag.h"

namespace dsag::testing {
namespace {

std::string Fixture(const std::string& name) { return FixturePath(name); }

nlohmann::json Json(const CommandResult& r) {
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

TEST(MetricsCommandsTest, MmdOfTheA2mOutputWithItselfIsZero) {
  const std::string a2m = Fixture("a2m/a2m_humanact12_generated_joints.npy");
  const auto j = Json(RunDsag({"metrics", "mmd", "--real", a2m, "--generated", a2m, "--json"}));
  EXPECT_EQ(j["variant"], "dsag");
  EXPECT_EQ(j["n_real"], 20);
  EXPECT_EQ(j["frames"], 60);
  EXPECT_LT(std::abs(j["mmd_a"].get<double>()), 1e-12);
  EXPECT_EQ(j["mmd_s"].get<double>(), 0.0);
}

TEST(MetricsCommandsTest, MmdGrowsWithAShiftAndIsThreadIndependent) {
  TempDir dir;
  auto a = formats::ReadNpy(Fixture("a2m/a2m_humanact12_generated_joints.npy"));
  std::vector<double> v = a.ToDouble();
  for (auto& x : v) x += 0.05;
  formats::WriteNpy(dir.File("shifted.npy"), formats::NpyArray::FromDouble(a.shape, v));
  const std::string real = Fixture("a2m/a2m_humanact12_generated_joints.npy");
  const auto one = RunDsag({"metrics", "mmd", "--real", real, "--generated",
                            dir.File("shifted.npy"), "--json", "--threads", "1"});
  const auto two = RunDsag({"metrics", "mmd", "--real", real, "--generated",
                            dir.File("shifted.npy"), "--json", "--threads", "2"});
  const auto j = Json(one);
  EXPECT_GT(j["mmd_a"].get<double>(), 1e-6);
  EXPECT_GT(j["mmd_s"].get<double>(), 1e-6);
  EXPECT_EQ(one.out, two.out);
}

TEST(MetricsCommandsTest, FidFromSavedStatsEqualsFidFromFeatures) {
  TempDir dir;
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0, 1);
  std::vector<double> real(200 * 4), gen(200 * 4);
  for (auto& x : real) x = n(rng);
  for (size_t i = 0; i < gen.size(); ++i) gen[i] = n(rng) + (i % 4 == 0 ? 1.0 : 0.0);
  formats::WriteNpy(dir.File("real.npy"), formats::NpyArray::FromDouble({200, 4}, real));
  formats::WriteNpy(dir.File("gen.npy"), formats::NpyArray::FromDouble({200, 4}, gen));
  const auto direct =
      Json(RunDsag({"metrics", "fid", "--real", dir.File("real.npy"), "--generated",
                    dir.File("gen.npy"), "--save-stats", dir.File("stats.npz"), "--json"}));
  const auto saved = Json(RunDsag({"metrics", "fid", "--real", dir.File("stats.npz"), "--generated",
                                   dir.File("gen.npy"), "--json"}));
  EXPECT_NEAR(direct["fid"].get<double>(), saved["fid"].get<double>(), 1e-9);
  EXPECT_NEAR(direct["fid"].get<double>(), 1.0, 0.5);  // Mean shift of 1 in one of 4 dims.
  // The saved statistics are never overwritten.
  const auto again = RunDsag({"metrics", "fid", "--real", dir.File("real.npy"), "--generated",
                              dir.File("gen.npy"), "--save-stats", dir.File("stats.npz")});
  EXPECT_EQ(again.exit_code, 1);
}

TEST(MetricsCommandsTest, FidTakesPytorchFidHabits) {
  TempDir dir;
  std::mt19937 rng(8);
  std::normal_distribution<double> n(0, 1);
  std::vector<double> real(100 * 3), few(3 * 6);
  for (auto& x : real) x = n(rng);
  for (auto& x : few) x = n(rng);
  formats::WriteNpy(dir.File("real.npy"), formats::NpyArray::FromDouble({100, 3}, real));
  formats::WriteNpy(dir.File("few.npy"), formats::NpyArray::FromDouble({3, 6}, few));
  // Positional inputs, as pytorch-fid takes them.
  const auto positional = Json(
      RunDsag({"metrics", "fid", dir.File("real.npy"), dir.File("real.npy"), "--json"}));
  // Identical inputs: 0, not -1e-12.
  EXPECT_EQ(positional["fid"].get<double>(), 0.0);
  EXPECT_GE(positional["fid"].get<double>(), 0.0);
  EXPECT_LE(std::abs(positional["raw_fid"].get<double>()), 1e-9);
  // One input with --save-stats: only its statistics.
  const auto saved = Json(RunDsag({"metrics", "fid", dir.File("real.npy"), "--save-stats",
                                   dir.File("s.npz"), "--json"}));
  EXPECT_EQ(saved["n"], 100);
  EXPECT_EQ(saved["dim"], 3);
  const auto z = formats::ReadNpz(dir.File("s.npz"));
  EXPECT_EQ(z.at("sigma").shape, (std::vector<int64_t>{3, 3}));
  // One input without --save-stats is a usage error.
  EXPECT_EQ(RunDsag({"metrics", "fid", dir.File("real.npy")}).exit_code, 1);
  // N <= D: a warning naming N and D.
  const auto rank = RunDsag({"metrics", "fid", dir.File("few.npy"), dir.File("few.npy")});
  EXPECT_EQ(rank.exit_code, 0) << rank.err;
  EXPECT_NE(rank.err.find("N = 3 features of D = 6"), std::string::npos) << rank.err;
}

TEST(MetricsCommandsTest, DiversityOverTheClassesPresent) {
  // action2motion's real labels lack some classes: score the ones present.
  TempDir dir;
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0, 1);
  std::vector<double> f(30 * 4);
  for (auto& x : f) x = n(rng);
  std::vector<int64_t> labels(30);
  for (int i = 0; i < 30; ++i) labels[i] = 1 + i % 3;  // Classes 1..3 of 0..4.
  formats::WriteNpy(dir.File("f.npy"), formats::NpyArray::FromDouble({30, 4}, f));
  formats::WriteNpy(dir.File("l.npy"), formats::NpyArray::FromInt64({30}, labels));
  const auto j = Json(RunDsag({"metrics", "diversity", "--features", dir.File("f.npy"), "--labels",
                               dir.File("l.npy"), "--num-classes", "5", "--json"}));
  EXPECT_EQ(j["classes_scored"], 3);
  EXPECT_EQ(j["absent_classes"], (std::vector<int64_t>{0, 4}));
  EXPECT_GT(j["multimodality"].get<double>(), 0.0);
}

TEST(MetricsCommandsTest, DiversityIsReproducibleForASeed) {
  TempDir dir;
  std::vector<double> f(60 * 3);
  std::vector<int64_t> labels(60);
  for (int i = 0; i < 60; ++i) {
    labels[i] = i % 3;
    for (int d = 0; d < 3; ++d) f[i * 3 + d] = std::sin(0.7 * i + d) + labels[i];
  }
  formats::WriteNpy(dir.File("f.npy"), formats::NpyArray::FromDouble({60, 3}, f));
  formats::WriteNpy(dir.File("y.npy"), formats::NpyArray::FromInt64({60}, labels));
  const std::vector<std::string> args = {"metrics",         "diversity", "--features",
                                         dir.File("f.npy"), "--labels",  dir.File("y.npy"),
                                         "--seed",          "3",         "--json"};
  const auto a = RunDsag(args), b = RunDsag(args);
  const auto j = Json(a);
  EXPECT_EQ(a.out, b.out);
  EXPECT_GT(j["diversity"].get<double>(), j["multimodality"].get<double>());
}

TEST(MetricsCommandsTest, ObjectArraysAreRejectedNamingTheFile) {
  const std::string bad = Fixture("npy/object.npy");
  const auto r = RunDsag({"metrics", "mmd", "--real", bad, "--generated", bad});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("object.npy"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace dsag::testing
