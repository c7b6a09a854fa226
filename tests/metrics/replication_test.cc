#include "metrics/replication.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "core/error.h"
#include "metrics/report.h"
#include "tests/metrics/interop.h"

namespace dsag::metrics {
namespace {

TEST(ReplicationTest, StandardErrorUsesPopulationSigma) {
  const Interval i = SummarizeReplications({1, 2, 3, 4});
  EXPECT_DOUBLE_EQ(i.mean, 2.5);
  EXPECT_DOUBLE_EQ(i.sigma, std::sqrt(1.25));  // ddof 0, not sqrt(5/3).
  EXPECT_DOUBLE_EQ(i.half_width, 1.96 * std::sqrt(1.25) / 2.0);
  EXPECT_EQ(i.count, 4);
}

TEST(ReplicationTest, ActorRuleIs196TimesVariance) {
  const Interval i = SummarizeReplications({1, 2, 3, 4}, IntervalRule::kActorVariance);
  EXPECT_DOUBLE_EQ(i.half_width, 1.96 * 1.25);
  EXPECT_EQ(i.rule, IntervalRule::kActorVariance);
}

TEST(ReplicationTest, MatchesNumpyStdAndVarOnTwentyReplications) {
  std::vector<double> values;
  std::mt19937 engine(3);
  std::normal_distribution<double> normal(10.0, 0.7);
  for (int r = 0; r < 20; ++r) values.push_back(normal(engine));
  std::ostringstream list;
  list.precision(17);
  for (double v : values) list << v << ",";
  testing::ScratchDir dir;
  const std::string out = testing::RunPythonCode(
      "import numpy as np\nv = np.array([" + list.str() +
          "])\nprint(repr(1.96 * np.std(v) / np.sqrt(len(v))), repr(1.96 * np.var(v)))\n",
      dir);
  std::istringstream parsed(out);
  double standard_error = 0.0, actor = 0.0;
  parsed >> standard_error >> actor;
  ASSERT_GT(standard_error, 0.0);
  EXPECT_NEAR(SummarizeReplications(values).half_width, standard_error, 1e-14);
  EXPECT_NEAR(SummarizeReplications(values, IntervalRule::kActorVariance).half_width, actor, 1e-14);
}

TEST(ReplicationTest, RejectsNoValuesAndNonFiniteValues) {
  EXPECT_THROW(SummarizeReplications({}), core::UsageError);
  EXPECT_THROW(SummarizeReplications({1.0, std::nan("")}), core::UsageError);
  EXPECT_THROW(ParseIntervalRule("1.96var"), core::UsageError);
  EXPECT_EQ(ParseIntervalRule("actor_variance"), IntervalRule::kActorVariance);
}

TEST(ReplicationTest, JsonNamesTheRule) {
  const nlohmann::ordered_json json = IntervalJson(SummarizeReplications({2.0, 4.0}));
  EXPECT_EQ(json["rule"], "standard_error");
  EXPECT_DOUBLE_EQ(json["mean"].get<double>(), 3.0);
  EXPECT_DOUBLE_EQ(json["half_width"].get<double>(), 1.96 * 1.0 / std::sqrt(2.0));
}

}  // namespace
}  // namespace dsag::metrics
