// The protocol of `dsag metrics score` on prepared inputs: draws, class
// counts, units, the interval text, the baseline gate and the tables.
#include "metrics/score.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "core/error.h"
#include "metrics/score_report.h"

namespace dsag::metrics {
namespace {

// n rows per class of `classes`, T frames of D values, spread `scale` metres,
// features = 4 values per row drawn from the row's class.
ScoreSide MakeSide(const std::string& name, const std::vector<int>& per_class, int64_t T, int64_t D,
                   double scale, double shift, bool features, uint32_t seed) {
  ScoreSide s;
  s.name = name;
  s.frames = T;
  s.dim = D;
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  for (size_t c = 0; c < per_class.size(); ++c)
    for (int k = 0; k < per_class[c]; ++k) {
      s.classes.push_back(static_cast<int>(c));
      for (int64_t v = 0; v < T * D; ++v)
        s.joints.push_back(static_cast<float>(scale * (g(rng) * 0.3 + shift + 0.1 * c)));
      if (features) {
        for (int f = 0; f < 4; ++f) s.features.push_back(static_cast<float>(g(rng) + c + shift));
        for (size_t l = 0; l < per_class.size(); ++l) s.logits.push_back(l == c ? 1.0f : 0.0f);
        s.target.push_back(static_cast<int>(c));
      }
    }
  s.n = static_cast<int64_t>(s.classes.size());
  if (features) {
    s.feature_dim = 4;
    s.num_logits = static_cast<int>(per_class.size());
  }
  return s;
}

TEST(ScoreTest, DrawsAreWithoutReplacementAndFollowTheSeedStream) {
  std::vector<int64_t> items(50);
  for (int i = 0; i < 50; ++i) items[i] = 100 + i;
  std::mt19937_64 a(DrawSeed(7, 3)), b(DrawSeed(7, 3)), c(DrawSeed(7, 4));
  const auto x = DrawWithoutReplacement(items, 20, a);
  EXPECT_EQ(x, DrawWithoutReplacement(items, 20, b));
  EXPECT_NE(x, DrawWithoutReplacement(items, 20, c));
  EXPECT_EQ(std::set<int64_t>(x.begin(), x.end()).size(), 20u);
  for (int64_t v : x) EXPECT_TRUE(v >= 100 && v < 150);
  EXPECT_EQ(DrawWithoutReplacement(items, 80, a).size(), 50u);  // at most all
  EXPECT_NE(DrawSeed(0, 0), DrawSeed(1, 0));
}

TEST(ScoreTest, UniformBelowIsUniform) {
  std::mt19937_64 rng(1);
  std::vector<int> count(3, 0);
  for (int i = 0; i < 30000; ++i) ++count[UniformBelow(3, rng)];
  for (int k : count) EXPECT_NEAR(k, 10000, 400);
  EXPECT_EQ(UniformBelow(1, rng), 0);
}

TEST(ScoreTest, ClassesMatchBySourceIdThenByName) {
  const auto m = MapClasses({"wave", "kick", "other"}, {7, -1, 9}, {"kick", "Wave!", "x"}, {-1, 7, 3});
  EXPECT_EQ(m, (std::vector<int>{1, 0, -1}));
}

TEST(ScoreTest, PerClassPresetDrawsTheCountAndPairsTheSmallerOne) {
  const ScoreSide real = MakeSide("real", {4, 6}, 3, 6, 1.0, 0.0, true, 1);
  const ScoreSide gen = MakeSide("gen", {8, 8}, 3, 6, 1.0, 0.1, true, 2);
  ScoreOptions o;
  o.ApplyPreset(5);
  o.repeats = 3;
  o.keep_draws = true;
  const ScoreResult r = Score(real, gen, {"a", "b"}, o);
  ASSERT_EQ(r.classes.size(), 2u);
  EXPECT_EQ(r.classes[0].drawn, 5);
  EXPECT_EQ(r.classes[0].mmd_pairs, 4);
  EXPECT_EQ(r.classes[1].mmd_pairs, 5);
  EXPECT_TRUE(r.classes[0].fid_rank_deficient);  // 4 samples, 4 feature dimensions
  // Per class, accuracy is over the class's drawn rows: weighted by the
  // draws, the classes give the replication's accuracy.
  for (const ReplicationScores& rep : r.replications) {
    ASSERT_EQ(rep.class_accuracy.size(), 2u);
    double weighted = 0;
    for (const ClassCounts& k : r.classes) weighted += *rep.class_accuracy[k.index] * static_cast<double>(k.drawn);
    EXPECT_NEAR(weighted / 10.0, *rep.accuracy, 1e-12);
  }
  ASSERT_EQ(r.draws.size(), 3u);
  EXPECT_EQ(r.draws[0].generated.size(), 10u);
  EXPECT_EQ(r.draws[0].mmd_real.size(), 9u);
  EXPECT_NE(r.draws[0].generated, r.draws[1].generated);
  EXPECT_FALSE(r.draws_are_whole_set);
  EXPECT_EQ(r.real_scored.size(), 10u);
  const auto s = Summarize(r, IntervalRule::kStandardError);
  std::set<std::string> names;
  for (const auto& m : s) names.insert(m.name);
  for (const char* k : {"mmd_a", "mmd_s", "fid", "diversity", "multimodality", "accuracy"})
    EXPECT_TRUE(names.count(k)) << k;
  EXPECT_DOUBLE_EQ(*r.replications[0].accuracy, 1.0);  // the logits are one-hot on the label
  EXPECT_DOUBLE_EQ(*r.real_accuracy, 1.0);
}

TEST(ScoreTest, WholeSetDrawsSayThatReplicationsShareTheSamples) {
  const ScoreSide real = MakeSide("real", {5, 5}, 2, 3, 1.0, 0.0, true, 1);
  const ScoreSide gen = MakeSide("gen", {5, 5}, 2, 3, 1.0, 0.1, true, 2);
  ScoreOptions o;
  o.repeats = 3;
  const ScoreResult r = Score(real, gen, {"a", "b"}, o);
  EXPECT_TRUE(r.draws_are_whole_set);
  ASSERT_FALSE(r.notes.empty());
  EXPECT_NE(r.notes[0].find("replications differ only"), std::string::npos);
  // The same samples: FID bit-identical in every replication.
  EXPECT_EQ(*r.replications[0].fid, *r.replications[2].fid);
}

TEST(ScoreTest, AGeneratedSetOfReplicationsScoresEachReplicationOnItsOwnRows) {
  const ScoreSide real = MakeSide("real", {4, 4}, 2, 3, 1.0, 0.0, true, 1);
  // 3 replications of 4 per class, in generation order: replication, class, row.
  ScoreSide gen = MakeSide("gen", {12, 12}, 2, 3, 1.0, 0.1, true, 2);
  gen.replications = 3;
  for (int64_t i = 0; i < gen.n; ++i) gen.replication.push_back(static_cast<int>((i % 12) / 4) + 1);
  ScoreOptions o;
  o.repeats = 3;
  o.keep_draws = true;
  const ScoreResult r = Score(real, gen, {"a", "b"}, o);
  EXPECT_EQ(r.generated_replications, 3);
  EXPECT_TRUE(r.draws_are_whole_set);  // each replication uses its whole set
  ASSERT_EQ(r.classes.size(), 2u);
  EXPECT_EQ(r.classes[0].generated, 12);
  EXPECT_EQ(r.classes[0].drawn, 4);
  ASSERT_EQ(r.draws.size(), 3u);
  for (int q = 0; q < 3; ++q) {
    ASSERT_EQ(r.draws[q].generated.size(), 8u);
    for (int64_t row : r.draws[q].generated) EXPECT_EQ(gen.replication[row], q + 1) << q;
  }
  EXPECT_NE(*r.replications[0].fid, *r.replications[1].fid);
  ASSERT_FALSE(r.notes.empty());
  EXPECT_NE(r.notes[0].find("holds 3 replications"), std::string::npos) << r.notes[0];
  // A per-class count above one replication's is refused, as is another R.
  ScoreOptions five = o;
  five.ApplyPreset(5);
  five.repeats = 3;
  EXPECT_THROW(Score(real, gen, {"a", "b"}, five), core::InputError);
  ScoreOptions twenty = o;
  twenty.repeats = 20;
  EXPECT_THROW(Score(real, gen, {"a", "b"}, twenty), core::UsageError);
  // Replications with different counts of a class.
  ScoreSide uneven = gen;
  uneven.replication[0] = 2;
  EXPECT_THROW(Score(real, uneven, {"a", "b"}, o), core::InputError);
}

TEST(ScoreTest, TooFewGeneratedSamplesOrMissingClassesAreInputErrors) {
  const ScoreSide real = MakeSide("real", {4, 4}, 2, 3, 1.0, 0.0, false, 1);
  ScoreOptions o;
  o.ApplyPreset(5);
  try {
    Score(real, MakeSide("gen", {8, 3}, 2, 3, 1.0, 0.0, false, 2), {"a", "b"}, o);
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("class 'b' has 3 generated samples"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(Score(real, MakeSide("gen", {8}, 2, 3, 1.0, 0.0, false, 2), {"a", "b"}, o),
               core::InputError);  // class b has none
  ScoreOptions all;
  const ScoreResult r = Score(real, MakeSide("gen", {3}, 2, 3, 1.0, 0.0, false, 2), {"a", "b"}, all);
  EXPECT_EQ(r.classes.size(), 1u);  // without a preset: the classes generated
  EXPECT_THROW(Score(MakeSide("real", {4}, 2, 3, 1.0, 0.0, false, 1),
                     MakeSide("gen", {3, 3}, 2, 3, 1.0, 0.0, false, 2), {"a", "b"}, all),
               core::InputError);  // a generated class the real side lacks
}

TEST(ScoreTest, MillimetresAndMixedUnitsAreRefused) {
  const ScoreSide m = MakeSide("metres", {4}, 4, 9, 1.0, 0.0, false, 1);
  const ScoreSide mm = MakeSide("mm", {4}, 4, 9, 1000.0, 0.0, false, 1);
  const ScoreSide cm = MakeSide("cm", {4}, 4, 9, 30.0, 0.0, false, 1);
  EXPECT_NO_THROW(CheckUnits(m, m));
  EXPECT_LT(MedianSpreadMetres(m), 2.0);
  EXPECT_THROW(CheckUnits(m, mm), core::InputError);
  EXPECT_THROW(CheckUnits(cm, m), core::InputError);
  const ScoreSide tenth = MakeSide("dm", {4}, 4, 9, 0.02, 0.0, false, 1);
  EXPECT_THROW(CheckUnits(m, tenth), core::InputError);  // 50x apart
}

TEST(ScoreTest, IntervalTextTakesItsDigitsFromTheHalfWidth) {
  EXPECT_EQ(FormatWithInterval(0.23456, 0.0412), "0.235±0.041");
  EXPECT_EQ(FormatWithInterval(123.456, 4.5), "123.5±4.5");
  EXPECT_EQ(FormatWithInterval(7.68832, 3e-12), "7.688±0.000");
  EXPECT_EQ(FormatWithInterval(1e-17, 0.0), "0.00±0.00");
}

nlohmann::json Summary(double fid, double fid_hw, double acc) {
  nlohmann::json j;
  j["summary"]["fid"] = {{"mean", fid}, {"half_width", fid_hw}};
  j["summary"]["accuracy"] = {{"mean", acc}, {"half_width", 0.01}};
  return j;
}

TEST(ScoreTest, GateIsDirectionAwareAndNeedsBothToleranceAndInterval) {
  GateOptions o;  // 5%
  EXPECT_FALSE(CompareToBaseline(Summary(10.4, 0, 0.9), Summary(10, 0, 0.9), o, "b").regressed);
  EXPECT_TRUE(CompareToBaseline(Summary(10.6, 0, 0.9), Summary(10, 0, 0.9), o, "b").regressed);
  // Beyond 5% but inside the baseline's interval: not a regression.
  EXPECT_FALSE(CompareToBaseline(Summary(10.6, 0, 0.9), Summary(10, 1.0, 0.9), o, "b").regressed);
  // Lower FID is an improvement; lower accuracy a regression.
  const GateResult g = CompareToBaseline(Summary(5, 0, 0.8), Summary(10, 0, 0.9), o, "b");
  EXPECT_TRUE(g.regressed);
  ASSERT_EQ(g.rows.size(), 2u);
  EXPECT_TRUE(g.rows[0].improved);
  EXPECT_TRUE(g.rows[1].regressed);
  GateOptions abs;
  abs.tolerance_abs = 1.0;
  EXPECT_FALSE(CompareToBaseline(Summary(10.9, 0, 0.9), Summary(10, 0, 0.9), abs, "b").regressed);
  EXPECT_TRUE(CompareToBaseline(Summary(11.1, 0, 0.9), Summary(10, 0, 0.9), abs, "b").regressed);
  // A metric the baseline has and this run lacks is listed, not silently passed.
  nlohmann::json only_fid;
  only_fid["summary"]["fid"] = {{"mean", 1.0}, {"half_width", 0.0}};
  nlohmann::json cur;
  cur["summary"]["mmd_a"] = {{"mean", 1.0}, {"half_width", 0.0}};
  EXPECT_EQ(CompareToBaseline(cur, only_fid, o, "b").missing, std::vector<std::string>{"fid"});
  EXPECT_THROW(CompareToBaseline(cur, nlohmann::json::object(), o, "b"), core::InputError);
  EXPECT_NE(GateMarkdown(g, o, "b.json").find("**regressed**"), std::string::npos);
}

}  // namespace
}  // namespace dsag::metrics
