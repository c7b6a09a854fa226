#include "metrics/diversity.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "metrics/numpy_random.h"
#include "tests/metrics/interop.h"

namespace dsag::metrics {
namespace {

using testing::RandomRows;
using testing::RunPythonCode;
using testing::RunReference;
using testing::ScratchDir;
using testing::WriteRaw;

TEST(NumpyRandomTest, RandIntMatchesRandomStateArrayAndScalarDraws) {
  // Ranges below, at and above powers of two, and the 32-bit limit.
  const std::vector<int64_t> highs = {2, 3, 7, 8, 9, 200, 3000, 2147483649LL, 4294967296LL};
  std::string list;
  for (int64_t high : highs) list += (list.empty() ? "" : ",") + std::to_string(high);
  for (uint32_t seed : {0u, 1u, 12345u, 4294967295u}) {
    const nlohmann::json ref =
        RunReference("randint --seed " + std::to_string(seed) + " --high " + list + " --count 50");
    for (int64_t high : highs) {
      LegacyRandomState random(seed);
      std::vector<int64_t> ours;
      for (int k = 0; k < 50; ++k) ours.push_back(random.RandInt(high));
      const auto& expected = ref[std::to_string(high)];
      EXPECT_EQ(ours, expected["array"].get<std::vector<int64_t>>()) << seed << " " << high;
      EXPECT_EQ(ours, expected["scalar"].get<std::vector<int64_t>>()) << seed << " " << high;
    }
  }
}

TEST(NumpyRandomTest, SingleValueRangeConsumesNoOutput) {
  ScratchDir dir;
  const std::string out = RunPythonCode(
      "import numpy as np\n"
      "r = np.random.RandomState(7)\n"
      "print(' '.join(str(int(r.randint(0, h))) for h in [1, 10, 1, 1, 5, 1, 1000]))\n",
      dir);
  LegacyRandomState random(7);
  std::string ours;
  for (int64_t h : {1, 10, 1, 1, 5, 1, 1000}) {
    if (!ours.empty()) ours += ' ';
    ours += std::to_string(random.RandInt(h));
  }
  EXPECT_EQ(ours + "\n", out);
}

TEST(NumpyRandomTest, SeedIsStdMt19937) {
  LegacyRandomState random(5489u);
  std::mt19937 engine(5489u);
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(random.NextUint32(), engine());
}

nlohmann::json Reference(const RowMatrix& features, const std::vector<int64_t>& labels,
                         int64_t seed, int64_t classes, int pairs, int per_class) {
  ScratchDir dir;
  WriteRaw(dir.File("f.bin"), features);
  WriteRaw(dir.File("l.bin"), labels);
  return RunReference(
      "diversity --x " + dir.File("f.bin") + " --labels " + dir.File("l.bin") + " --shape " +
      std::to_string(features.rows()) + "," + std::to_string(features.cols()) + " --seed " +
      std::to_string(seed) + " --num-labels " + std::to_string(classes) + " --diversity-pairs " +
      std::to_string(pairs) + " --multimodality-pairs " + std::to_string(per_class));
}

std::vector<int64_t> Labels(int64_t n, int64_t classes, uint32_t seed) {
  std::mt19937 engine(seed);
  std::vector<int64_t> labels(n);
  for (int64_t i = 0; i < n; ++i) labels[i] = i < classes ? i : engine() % classes;
  return labels;
}

TEST(DiversityTest, MatchesActionToMotionReferenceForTheSameSeed) {
  const RowMatrix features = RandomRows(300, 16, 9);
  const std::vector<int64_t> labels = Labels(300, 12, 10);
  for (int64_t seed : {0, 42, 1234567}) {
    DiversityOptions options;
    options.seed = seed;
    const DiversityResult ours = ComputeDiversity(features, labels, options);
    const nlohmann::json ref = Reference(features, labels, seed, 12, 200, 20);
    EXPECT_NEAR(ours.diversity, ref["diversity"].get<double>(), 1e-12) << seed;
    EXPECT_NEAR(ours.multimodality, ref["multimodality"].get<double>(), 1e-12) << seed;
    EXPECT_EQ(ours.num_classes, 12);
    EXPECT_GT(ours.draws, 400);
  }
}

TEST(DiversityTest, PairCountsAreOptions) {
  // A rare class (1 of 50) makes the same-class search loop many times.
  const RowMatrix features = RandomRows(50, 5, 11);
  std::vector<int64_t> labels(50, 0);
  labels[17] = 1;
  DiversityOptions options;
  options.seed = 3;
  options.diversity_pairs = 37;
  options.multimodality_pairs = 5;
  const DiversityResult ours = ComputeDiversity(features, labels, options);
  const nlohmann::json ref = Reference(features, labels, 3, 2, 37, 5);
  EXPECT_NEAR(ours.diversity, ref["diversity"].get<double>(), 1e-12);
  EXPECT_NEAR(ours.multimodality, ref["multimodality"].get<double>(), 1e-12);
}

TEST(DiversityTest, SameSeedSameNumbersOtherSeedOtherNumbers) {
  const RowMatrix features = RandomRows(80, 6, 12);
  const std::vector<int64_t> labels = Labels(80, 4, 13);
  DiversityOptions options;
  const DiversityResult a = ComputeDiversity(features, labels, options);
  const DiversityResult b = ComputeDiversity(features, labels, options);
  options.seed = 1;
  const DiversityResult c = ComputeDiversity(features, labels, options);
  EXPECT_EQ(a.diversity, b.diversity);
  EXPECT_EQ(a.multimodality, b.multimodality);
  EXPECT_NE(a.diversity, c.diversity);
}

TEST(DiversityTest, AbsentClassesAreLeftOutAndListed) {
  // action2motion's real labels lack classes 0 and 10 of 12: the reference
  // loops forever; here multimodality is over the classes present, drawing
  // exactly what the reference draws for them.
  const RowMatrix features = RandomRows(6, 3, 14);
  DiversityOptions options;
  options.num_classes = 4;
  const DiversityResult four = ComputeDiversity(features, {0, 1, 2, 0, 1, 2}, options, "feats.npy");
  options.num_classes = 3;
  const DiversityResult three = ComputeDiversity(features, {0, 1, 2, 0, 1, 2}, options, "feats.npy");
  EXPECT_EQ(four.absent_classes, std::vector<int64_t>{3});
  EXPECT_EQ(four.classes_scored, 3);
  EXPECT_EQ(four.num_classes, 4);
  EXPECT_DOUBLE_EQ(four.multimodality, three.multimodality);
  EXPECT_DOUBLE_EQ(four.diversity, three.diversity);
  EXPECT_TRUE(three.absent_classes.empty());
}

TEST(DiversityTest, AClassOfOneSamplePairsItWithItself) {
  const RowMatrix features = RandomRows(7, 3, 15);
  DiversityOptions options;
  const DiversityResult r = ComputeDiversity(features, {0, 0, 0, 1, 1, 1, 2}, options);
  // Every one of class 2's 20 pairs is (6, 6), at distance 0.
  EXPECT_GE(r.self_pairs, options.multimodality_pairs);
  EXPECT_EQ(r.classes_scored, 3);
}

TEST(DiversityTest, RejectsOutOfRangeLabelAndLengthMismatch) {
  const RowMatrix features = RandomRows(6, 3, 14);
  DiversityOptions options;
  options.num_classes = 4;
  try {
    ComputeDiversity(features, {0, 1, 2, 0, 9, 2}, options, "feats.npy");
    FAIL() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("index 4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ComputeDiversity(features, {0, 1, 2}, options), core::InputError);
  options.seed = -1;
  EXPECT_THROW(ComputeDiversity(features, {0, 1, 2, 3, 1, 2}, options), core::UsageError);
}

}  // namespace
}  // namespace dsag::metrics
