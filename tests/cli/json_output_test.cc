// stdout is the result: every command given --json prints exactly one JSON
// document (parsed here with a real parser, so "Extra data" or a text line
// before it fails), and the summary commands print text without it.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "formats/dataset.h"
#include "tests/cli/run_dsag.h"
#include "tests/cli/tiny_dataset.h"

namespace dsag::testing {
namespace {

nlohmann::json JsonOf(std::vector<std::string> args) {
  std::string what;
  for (const auto& a : args) what += a + " ";
  args.push_back("--json");
  const CommandResult r = RunDsag(args);
  EXPECT_EQ(r.exit_code, 0) << what << "\n" << r.err;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(r.out);
  } catch (const nlohmann::json::parse_error& e) {
    ADD_FAILURE() << what << ": stdout is not one JSON document (" << e.what() << "):\n" << r.out;
  }
  EXPECT_TRUE(j.is_object()) << what;
  return j;
}

bool IsJson(const std::string& text) {
  try {
    (void)nlohmann::json::parse(text);
    return true;
  } catch (const nlohmann::json::parse_error&) {
    return false;
  }
}

TEST(JsonOutputTest, EveryCommandPrintsOneJsonDocumentWithJson) {
  TempDir dir;
  const auto f = [&](const std::string& name) { return dir.File(name); };
  // The data path.
  EXPECT_EQ(JsonOf({"synth", "--out", f("corpus"), "--format", "expose", "--classes", "3",
                    "--per-class", "4", "-q"})["sequences"],
            12);
  const auto prep = JsonOf({"prep", "--in", f("corpus"), "--out", f("ds.h5"), "--no-refine", "--set",
                            "filters.front_facing.mode=off", "-q"});
  EXPECT_GT(prep["sequences"].get<int>(), 4);
  EXPECT_EQ(JsonOf({"refine", "--in", f("ds.h5"), "--out", f("refined.h5"), "--method", "savgol",
                    "-q"})["method"],
            "savgol");
  EXPECT_EQ(JsonOf({"merge", f("merged.h5"), f("ds.h5"), "-q"})["sequences"], prep["sequences"]);
  EXPECT_TRUE(JsonOf({"inspect", f("ds.h5")}).contains("classes"));
  EXPECT_EQ(JsonOf({"export", "--in", f("ds.h5"), "--to", "npz", "--out", f("ds.npz"), "-q"})["sequences"],
            prep["sequences"]);
  EXPECT_EQ(JsonOf({"import", "--source", "ntu-kinect", "--in", FixturePath("import/ntu"), "--out",
                    f("ntu.h5"), "-q"})["sequences"],
            2);
  EXPECT_EQ(JsonOf({"validate", f("ds.h5"), f("refined.h5")})["ok"], true);
  EXPECT_EQ(JsonOf({"topology", "smplh52"})["joints"].size(), 52u);
  EXPECT_TRUE(JsonOf({"compare", "--reference", f("corpus/truth.h5"), "--candidate", f("ds.h5")})
                  .contains("mpjpe_mm"));
  EXPECT_EQ(JsonOf({"render", "--in", f("ds.h5"), "--out", f("sheet.png"), "--sheet", "2", "-q"})["kind"],
            "contact_sheet");
  EXPECT_TRUE(JsonOf({"metrics", "mmd", "--real", f("ds.h5"), "--generated", f("refined.h5")})
                  .contains("mmd_a"));
  EXPECT_TRUE(JsonOf({"version"}).is_object());

  // The torch commands on a tiny dataset (two splits, three classes).
  core::Dataset d = TinyDataset(4, 40);
  for (auto& q : d.sequences) q.splits = {{"cross_subject", q.splits.at("xsub")}};
  formats::WriteDataset(f("tiny.h5"), d);
  EXPECT_GT(JsonOf({"classifier", "describe", "--arch", "ctrgcn-lite", "--topology", "smplh52",
                    "--num-classes", "3"})["parameters"].get<int64_t>(),
            0);
  JsonOf({"classifier", "train", "--data", f("tiny.h5"), "--split", "xsub", "--epochs", "0",
          "--out", f("clf.pt"), "-q"});
  EXPECT_TRUE(JsonOf({"classifier", "eval", "--data", f("tiny.h5"), "--split", "xsub:test",
                      "--model", f("clf.pt"), "-q"})
                  .contains("top1"));
  EXPECT_EQ(JsonOf({"classifier", "features", "--data", f("tiny.h5"), "--split", "xsub:test",
                    "--model", f("clf.pt"), "--out", f("feats.npy"), "-q"})["features"],
            f("feats.npy"));
  JsonOf({"classifier", "export", f("clf.pt"), "--out", f("clf_state.pt"), "-q"});
  EXPECT_TRUE(JsonOf({"metrics", "fid", f("feats.npy"), f("feats.npy")}).contains("fid"));
  EXPECT_GT(JsonOf({"train", "--config", "tiny", "--print-model", "--num-classes", "3"})["parameters"]
                .get<int64_t>(),
            0);
  JsonOf({"train", "--data", f("tiny.h5"), "--split", "xsub", "--config", "tiny", "--epochs", "1",
          "--set", "batch_size=4", "--out", f("run"), "-q"});
  EXPECT_GT(JsonOf({"generate", "--checkpoint", f("run/last.pt"), "--out", f("gen.h5"), "--per-class",
                    "2", "-q"})["sequences"].get<int>(),
            0);
  JsonOf({"export-model", f("run/last.pt"), "--out", f("gen_state.pt"), "-q"});
  EXPECT_TRUE(JsonOf({"metrics", "score", "--real", f("tiny.h5"), "--split", "xsub:test",
                      "--generated", f("gen.h5"), "--out", f("score"), "--repeats", "2",
                      "--no-cache", "-q"})
                  .contains("summary"));
}

TEST(JsonOutputTest, SummaryCommandsPrintTextWithoutJson) {
  TempDir dir;
  const auto synth = RunDsag({"synth", "--out", dir.File("corpus"), "--format", "expose",
                              "--classes", "2", "--per-class", "2", "-q"});
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  EXPECT_FALSE(IsJson(synth.out)) << synth.out;
  EXPECT_EQ(synth.out.rfind("dsag synth: ", 0), 0u) << synth.out;
  EXPECT_NE(synth.out.find("sequences"), std::string::npos);
  const auto prep = RunDsag({"prep", "--in", dir.File("corpus"), "--out", dir.File("ds.h5"),
                             "--no-refine", "--set", "filters.front_facing.mode=off", "-q"});
  ASSERT_EQ(prep.exit_code, 0) << prep.err;
  EXPECT_FALSE(IsJson(prep.out)) << prep.out;
  EXPECT_NE(prep.out.find("rejects_by_reason"), std::string::npos) << prep.out;
}

}  // namespace
}  // namespace dsag::testing
