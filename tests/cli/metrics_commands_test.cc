// dsag metrics mmd | fid | diversity as a user runs them on .npy files.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "formats/dataset.h"
#include "formats/npy.h"
#include "tests/cli/run_dsag.h"
#include "tests/cli/tiny_dataset.h"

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

// The padded (N, T, P, J, 3) arrays a user would build by hand from `d`'s
// sequences `which`: the last frame repeated up to T, a one-actor sequence's
// actor copied into every slot.
std::vector<float> PaddedJoints(const core::Dataset& d, const std::vector<int>& which, int T,
                                int slots, int first_actor = 0) {
  const int J = d.skeleton.num_joints();
  std::vector<float> out;
  for (int i : which) {
    const core::Sequence& q = d.sequences[i];
    for (int t = 0; t < T; ++t)
      for (int p = 0; p < slots; ++p) {
        const auto& a = q.actors[std::min<size_t>(first_actor + p, q.actors.size() - 1)];
        const int f = std::min(t, q.num_frames - 1);
        out.insert(out.end(), a.joints.begin() + f * J * 3, a.joints.begin() + (f + 1) * J * 3);
      }
  }
  return out;
}

// `metrics mmd` reads a dataset split as the arrays a user would pad by hand.
TEST(MetricsCommandsTest, MmdOfDatasetSplitsEqualsMmdOfTheirPaddedArrays) {
  TempDir dir;
  core::Dataset d = TinyDataset(4, 20);  // split k % 2, 3 classes, class 2 has two actors
  std::vector<int> train, test;
  int T = 0;
  for (int i = 0; i < static_cast<int>(d.sequences.size()); ++i) {
    core::Sequence& q = d.sequences[i];
    q.splits = {{"cross_subject", q.splits.at("xsub")}};  // prep's name
    (q.splits.at("cross_subject") == 0 ? train : test).push_back(i);
    if (q.splits.at("cross_subject") == 0) T = std::max(T, q.num_frames);
  }
  formats::WriteDataset(dir.File("ds.h5"), d);
  const int n = static_cast<int>(train.size());
  ASSERT_EQ(n, static_cast<int>(test.size()));
  formats::WriteNpy(dir.File("test.npy"),
                    formats::NpyArray::FromFloat({n, T, 2, 52, 3}, PaddedJoints(d, test, T, 2)));
  formats::WriteNpy(dir.File("train.npy"),
                    formats::NpyArray::FromFloat({n, T, 2, 52, 3}, PaddedJoints(d, train, T, 2)));
  const auto from_h5 = Json(RunDsag({"metrics", "mmd", "--real", dir.File("ds.h5"), "--split",
                                     "xsub:test", "--generated", dir.File("ds.h5"),
                                     "--split-generated", "xsub:train", "--json"}));
  const auto from_npy = Json(RunDsag({"metrics", "mmd", "--real", dir.File("test.npy"),
                                      "--generated", dir.File("train.npy"), "--json"}));
  EXPECT_GT(from_npy["mmd_a"].get<double>(), 1e-4);
  EXPECT_NEAR(from_h5["mmd_a"].get<double>(), from_npy["mmd_a"].get<double>(), 1e-12);
  EXPECT_NEAR(from_h5["mmd_s"].get<double>(), from_npy["mmd_s"].get<double>(), 1e-12);
  EXPECT_EQ(from_h5["frames"], T);
  EXPECT_EQ(from_h5["inputs"]["prepared"], true);
  EXPECT_EQ(from_h5["inputs"]["actor_slots"], 2);
  EXPECT_EQ(from_h5["inputs"]["real"], dir.File("ds.h5") + " (cross_subject:test)");
  EXPECT_EQ(from_npy["inputs"]["prepared"], false);

  // --actor 2: one slot holding the second actor (the only one where there is one).
  formats::WriteNpy(dir.File("test2.npy"), formats::NpyArray::FromFloat(
                                               {n, T, 52, 3}, PaddedJoints(d, test, T, 1, 1)));
  formats::WriteNpy(dir.File("train2.npy"), formats::NpyArray::FromFloat(
                                                {n, T, 52, 3}, PaddedJoints(d, train, T, 1, 1)));
  const auto actor2 = Json(RunDsag({"metrics", "mmd", "--real", dir.File("ds.h5"), "--split",
                                    "xsub:test", "--generated", dir.File("ds.h5"),
                                    "--split-generated", "xsub:train", "--actor", "2", "--json"}));
  const auto actor2_npy = Json(RunDsag({"metrics", "mmd", "--real", dir.File("test2.npy"),
                                        "--generated", dir.File("train2.npy"), "--json"}));
  EXPECT_EQ(actor2["values_per_frame"], 52 * 3);
  EXPECT_NEAR(actor2["mmd_a"].get<double>(), actor2_npy["mmd_a"].get<double>(), 1e-12);

  // --by-class: the dataset's labels, with the class names beside them.
  const auto by_class = Json(RunDsag({"metrics", "mmd", "--real", dir.File("ds.h5"), "--split",
                                      "xsub:test", "--generated", dir.File("ds.h5"),
                                      "--split-generated", "xsub:train", "--by-class", "--json"}));
  ASSERT_EQ(by_class["classes"].size(), 3u);
  EXPECT_EQ(by_class["classes"][2]["name"], "shake hands");
  EXPECT_EQ(by_class["inputs"]["class_table"], dir.File("ds.h5") + " (cross_subject:test)");
}

// Ragged arrays with lengths, and .npz members by --key.
TEST(MetricsCommandsTest, MmdTakesRaggedArraysAndNpzMembers) {
  TempDir dir;
  std::mt19937 rng(3);
  std::normal_distribution<float> g(0, 1);
  const int N = 6, T = 10, J = 24;
  std::vector<float> v(N * T * J * 3);
  for (auto& x : v) x = g(rng);
  std::vector<int64_t> lengths = {4, 10, 7, 3, 9, 10};
  // The same motion padded by hand (last valid frame repeated) and ragged with lengths.
  std::vector<float> padded = v;
  for (int i = 0; i < N; ++i)
    for (int t = lengths[i]; t < T; ++t)
      std::copy_n(v.begin() + (i * T + lengths[i] - 1) * J * 3, J * 3,
                  padded.begin() + (i * T + t) * J * 3);
  std::vector<float> other(v.size());
  for (auto& x : other) x = g(rng) + 0.3f;
  formats::WriteNpy(dir.File("ragged.npy"), formats::NpyArray::FromFloat({N, T, J, 3}, v));
  formats::WriteNpy(dir.File("padded.npy"), formats::NpyArray::FromFloat({N, T, J, 3}, padded));
  formats::WriteNpy(dir.File("lengths.npy"), formats::NpyArray::FromInt64({N}, lengths));
  formats::WriteNpy(dir.File("other.npy"), formats::NpyArray::FromFloat({N, T, J, 3}, other));
  const auto ragged = Json(RunDsag({"metrics", "mmd", "--real", dir.File("ragged.npy"),
                                    "--lengths-real", dir.File("lengths.npy"), "--generated",
                                    dir.File("other.npy"), "--json"}));
  const auto by_hand = Json(RunDsag({"metrics", "mmd", "--real", dir.File("padded.npy"),
                                     "--generated", dir.File("other.npy"), "--json"}));
  EXPECT_NEAR(ragged["mmd_a"].get<double>(), by_hand["mmd_a"].get<double>(), 1e-9);
  EXPECT_EQ(ragged["inputs"]["length_policy"], "pad_last");

  formats::NpzArchive a, b;
  a["poses"] = formats::NpyArray::FromFloat({N, T, J, 3}, padded);
  a["labels"] = formats::NpyArray::FromInt64({N}, std::vector<int64_t>(N, 0));
  b["arr_0"] = formats::NpyArray::FromFloat({N, T, J, 3}, other);
  formats::WriteNpz(dir.File("a.npz"), a, true);
  formats::WriteNpz(dir.File("b.npz"), b, false);
  // The only member of b.npz is read without a key; a.npz's (beside labels) needs --key.
  const auto npz = Json(RunDsag({"metrics", "mmd", "--real", dir.File("a.npz"), "--key", "poses",
                                 "--generated", dir.File("b.npz"), "--key-generated", "arr_0",
                                 "--json"}));
  EXPECT_NEAR(npz["mmd_a"].get<double>(), by_hand["mmd_a"].get<double>(), 1e-9);
  const auto missing =
      RunDsag({"metrics", "mmd", "--real", dir.File("a.npz"), "--generated", dir.File("b.npz")});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("members: labels, poses"), std::string::npos) << missing.err;
  const auto no_npz = RunDsag({"metrics", "mmd", "--real", dir.File("padded.npy"), "--generated",
                               dir.File("other.npy"), "--key", "poses"});
  EXPECT_EQ(no_npz.exit_code, 1);
  EXPECT_NE(no_npz.err.find("neither input is an .npz"), std::string::npos) << no_npz.err;

  // Different T without --frames: a clear error; with --frames, resampled.
  formats::WriteNpy(dir.File("short.npy"),
                    formats::NpyArray::FromFloat({N, 5, J, 3}, std::vector<float>(N * 5 * J * 3, 0.5f)));
  const auto differ =
      RunDsag({"metrics", "mmd", "--real", dir.File("padded.npy"), "--generated", dir.File("short.npy")});
  EXPECT_EQ(differ.exit_code, 1);
  EXPECT_NE(differ.err.find("--frames"), std::string::npos) << differ.err;
  const auto resampled = Json(RunDsag({"metrics", "mmd", "--real", dir.File("padded.npy"), "--generated",
                                       dir.File("short.npy"), "--frames", "8", "--length",
                                       "resample", "--json"}));
  EXPECT_EQ(resampled["frames"], 8);
  EXPECT_EQ(resampled["inputs"]["length_policy"], "resample_linear");
}

// FID and diversity take an .npz of features; a dataset is sent to the
// commands that make features.
TEST(MetricsCommandsTest, FeaturesFromNpzAndDatasetsRefusedWithTheWayOut) {
  TempDir dir;
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  std::vector<double> f(60 * 4);
  for (auto& x : f) x = g(rng);
  std::vector<int64_t> labels(60);
  for (int i = 0; i < 60; ++i) labels[i] = i % 3;
  formats::NpzArchive z;
  z["features"] = formats::NpyArray::FromDouble({60, 4}, f);
  z["labels"] = formats::NpyArray::FromInt64({60}, labels);
  formats::WriteNpz(dir.File("f.npz"), z, true);
  formats::WriteNpy(dir.File("f.npy"), formats::NpyArray::FromDouble({60, 4}, f));
  formats::WriteNpy(dir.File("l.npy"), formats::NpyArray::FromInt64({60}, labels));
  const auto fid = Json(RunDsag({"metrics", "fid", dir.File("f.npz"), dir.File("f.npy"), "--json"}));
  EXPECT_NEAR(fid["fid"].get<double>(), 0.0, 1e-9);
  EXPECT_EQ(fid["n_real"], 60);
  const auto from_npz = RunDsag({"metrics", "diversity", "--features", dir.File("f.npz"), "--json"});
  const auto from_npy = RunDsag({"metrics", "diversity", "--features", dir.File("f.npy"), "--labels",
                                 dir.File("l.npy"), "--json"});
  EXPECT_EQ(Json(from_npz)["diversity"], Json(from_npy)["diversity"]);
  EXPECT_EQ(Json(from_npz)["multimodality"], Json(from_npy)["multimodality"]);

  formats::WriteDataset(dir.File("ds.h5"), TinyDataset());
  const auto h5 = RunDsag({"metrics", "fid", dir.File("ds.h5"), dir.File("f.npy")});
  EXPECT_EQ(h5.exit_code, 1);
  EXPECT_NE(h5.err.find("classifier features"), std::string::npos) << h5.err;
  const auto no_labels = RunDsag({"metrics", "diversity", "--features", dir.File("f.npy")});
  EXPECT_EQ(no_labels.exit_code, 1);
  EXPECT_NE(no_labels.err.find("--labels"), std::string::npos) << no_labels.err;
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
