// dsag metrics score | table as a user runs them: the scores against an
// independent NumPy/SciPy recomputation from the same features and draws,
// reproducibility, the CI gate's exit codes, the feature cache, every form of
// generated set, and the bad inputs the protocol must refuse.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "formats/dataset.h"
#include "formats/npy.h"
#include "tests/cli/run_dsag.h"
#include "tests/cli/tiny_dataset.h"

namespace dsag::testing {
namespace {

namespace fs = std::filesystem;

nlohmann::json ReadJson(const std::string& path) { return nlohmann::json::parse(Slurp(path)); }

int RunPython(const std::string& args, std::string* out) {
  return RunShell(std::string(DSAG_PYTHON) + " " + args, out);
}

// tests/cli/score_reference.py's verdict on a run scored with --dump.
nlohmann::json ReferenceCheck(const std::string& dump, const std::string& out) {
  std::string py;
  const int rc = RunPython(
      SourcePath("tests/cli/score_reference.py") + " " + dump + " " + out + "/metrics.json", &py);
  EXPECT_EQ(rc, 0) << py;
  try {
    return nlohmann::json::parse(py);
  } catch (const nlohmann::json::exception&) {
    ADD_FAILURE() << "not JSON: " << py;
    return {{"ok", false}};
  }
}

// A generated set: the test split's joints cut or padded to 32 frames, with
// noise of `sigma` metres, times `scale`, as an .npz.
void WriteGenerated(const std::string& data, const std::string& path, double sigma, double scale = 1.0,
                    int label_offset = 0, int copies = 2, uint32_t seed = 12345) {
  const core::Dataset d = formats::ReadDataset(data);
  const int T = 32, J = d.skeleton.num_joints();
  std::vector<float> joints;
  std::vector<int64_t> labels, lengths;
  uint32_t state = seed;
  auto noise = [&] {
    state = state * 1664525u + 1013904223u;
    return (static_cast<double>(state >> 8) / (1 << 24) - 0.5) * 2.0 * sigma;
  };
  for (int copy = 0; copy < copies; ++copy)
    for (const core::Sequence& s : d.sequences) {
      if (s.splits.at("cross_subject") != 1) continue;
      for (int t = 0; t < T; ++t) {
        const int src = std::min(t, s.num_frames - 1);
        for (int k = 0; k < J * 3; ++k)
          joints.push_back(static_cast<float>((s.actors[0].joints[src * J * 3 + k] + noise()) * scale));
      }
      labels.push_back(s.label + label_offset);
      lengths.push_back(std::min(T, s.num_frames));
    }
  const int64_t n = static_cast<int64_t>(labels.size());
  formats::NpzArchive a;
  a["joints"] = formats::NpyArray::FromFloat({n, T, J, 3}, joints);
  a["labels"] = formats::NpyArray::FromInt64({n}, labels);
  a["lengths"] = formats::NpyArray::FromInt64({n}, lengths);
  formats::WriteNpz(path, a, true);
}

class ScoreCommandsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    core::Dataset d = TinyDataset(6, 40);
    for (auto& s : d.sequences) {
      const uint8_t part = s.splits.at("xsub");
      s.splits.clear();
      s.splits["cross_subject"] = part;
    }
    data_ = dir_->File("data.h5");
    formats::WriteDataset(data_, d);
    const CommandResult r = RunDsag({"classifier", "train", "--data", data_, "--split", "xsub",
                                     "--epochs", "2", "--set", "batch_size=4", "--out",
                                     dir_->File("clf.pt"), "-q", "--threads", "2"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    gen_ = dir_->File("gen.npz");
    WriteGenerated(data_, gen_, 0.02);
  }
  static void TearDownTestSuite() { delete dir_; }

  // A score of gen_ with the classifier; extra arguments appended.
  static CommandResult Score(const std::string& out, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"metrics", "score", "--real", data_, "--split", "xsub:test",
                                     "--generated", gen_, "--classifier", dir_->File("clf.pt"),
                                     "--out", out, "--repeats", "4", "--per-class", "3"};
    if (std::find(extra.begin(), extra.end(), "--cache") == extra.end())
      args.insert(args.end(), {"--cache", dir_->File("cache")});
    args.insert(args.end(), extra.begin(), extra.end());
    return RunDsag(args);
  }

  static TempDir* dir_;
  static std::string data_, gen_;
};
TempDir* ScoreCommandsTest::dir_ = nullptr;
std::string ScoreCommandsTest::data_, ScoreCommandsTest::gen_;

TEST_F(ScoreCommandsTest, AgreesWithNumpyScipyOnTheSameFeaturesAndDraws) {
  const std::string out = dir_->File("ref"), dump = dir_->File("ref-dump");
  const CommandResult r = Score(out, {"--dump", dump, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json check = ReferenceCheck(dump, out);
  EXPECT_TRUE(check["ok"].get<bool>()) << check.dump();
  EXPECT_EQ(check["replications"], 4);
  EXPECT_LT(check["worst_relative"].get<double>(), 1e-6);

  const nlohmann::json stdout_json = nlohmann::json::parse(r.out);
  const nlohmann::json m = ReadJson(out + "/metrics.json");
  EXPECT_EQ(stdout_json["summary"], m["summary"]);
  for (const char* k : {"mmd_a", "mmd_s", "fid", "diversity", "multimodality", "accuracy"})
    ASSERT_TRUE(m["summary"].contains(k)) << k;
  EXPECT_EQ(m["protocol"]["per_class"], 3);
  EXPECT_EQ(m["protocol"]["frames"], 32);
  EXPECT_EQ(m["classes"].size(), 3u);
  EXPECT_EQ(m["classes"][0]["drawn"], 3);
  EXPECT_EQ(m["classes"][0]["mmd_pairs"], 3);
  for (const auto& c : m["classes"]) {
    EXPECT_GE(c["accuracy"].get<double>(), 0.0);
    EXPECT_LE(c["accuracy"].get<double>(), 1.0);
  }
  EXPECT_EQ(m["classifier"]["arch"], "ctrgcn-lite");
  EXPECT_EQ(m["inputs"]["class_names"][2], "shake hands");
  // 6 generated per class, 3 drawn: replications differ.
  EXPECT_FALSE(m["protocol"]["draws_are_whole_set"].get<bool>());
  EXPECT_GT(m["summary"]["fid"]["sigma"].get<double>(), 0.0);
  for (const char* f : {"metrics.md", "metrics.csv", "per_class.csv", "per_class_fid.png"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  EXPECT_EQ(Slurp(out + "/per_class_fid.png").substr(1, 3), "PNG");
  const std::string md = Slurp(out + "/metrics.md");
  EXPECT_NE(md.find("| MMD-A ↓ |"), std::string::npos) << md;
  EXPECT_NE(md.find("±"), std::string::npos);
  EXPECT_NE(md.find("MMD variant dsag"), std::string::npos);
  EXPECT_EQ(Slurp(out + "/metrics.csv").substr(0, 38), "metric,mean,half_width,sigma,count,rul");
  EXPECT_NE(Slurp(out + "/per_class.csv").find("\n2,shake hands,3,6,3,3,"), std::string::npos)
      << Slurp(out + "/per_class.csv");
}

TEST_F(ScoreCommandsTest, PerClassFidAgreesWhereClassesOutnumberTheFeatureDimensions) {
  // 72 per class > 64 feature dimensions: per-class FID is full rank and
  // checked against pytorch-fid's route too. Two NumPy sets, T cut to 4.
  WriteGenerated(data_, dir_->File("big_real.npz"), 0.02, 1.0, 0, 24, 1);
  WriteGenerated(data_, dir_->File("big_gen.npz"), 0.02, 1.0, 0, 24, 2);
  const std::string out = dir_->File("big"), dump = dir_->File("big-dump");
  const CommandResult r = RunDsag({"metrics", "score", "--real", dir_->File("big_real.npz"),
                                   "--generated", dir_->File("big_gen.npz"), "--classifier",
                                   dir_->File("clf.pt"), "--out", out, "--frames", "4",
                                   "--repeats", "3", "--per-class", "70", "--no-cache", "--dump",
                                   dump});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json check = ReferenceCheck(dump, out);
  EXPECT_TRUE(check["ok"].get<bool>()) << check.dump();
  EXPECT_EQ(check["classes_fid_checked"], 3) << check.dump();
  const nlohmann::json m = ReadJson(out + "/metrics.json");
  EXPECT_EQ(m["inputs"]["class_table_from"].get<std::string>().find("the classifier"), 0u);
  EXPECT_EQ(m["inputs"]["class_names"][1], "bend right knee");
  for (const auto& c : m["classes"]) EXPECT_FALSE(c["fid_rank_deficient"].get<bool>());
}

TEST_F(ScoreCommandsTest, SameInputsAndSeedGiveTheSameNumbersWhateverTheThreads) {
  ASSERT_EQ(Score(dir_->File("t1"), {"--threads", "1", "--seed", "7"}).exit_code, 0);
  ASSERT_EQ(Score(dir_->File("t2"), {"--threads", "2", "--seed", "7"}).exit_code, 0);
  ASSERT_EQ(Score(dir_->File("t3"), {"--threads", "2", "--seed", "8"}).exit_code, 0);
  nlohmann::json a = ReadJson(dir_->File("t1/metrics.json"));
  nlohmann::json b = ReadJson(dir_->File("t2/metrics.json"));
  nlohmann::json c = ReadJson(dir_->File("t3/metrics.json"));
  for (auto* j : {&a, &b, &c}) {
    j->erase("timings");
    (*j)["inputs"].erase("command_line");
  }
  EXPECT_EQ(a.dump(), b.dump());
  EXPECT_NE(a["replications"], c["replications"]);
  EXPECT_EQ(Slurp(dir_->File("t1/metrics.md")), Slurp(dir_->File("t2/metrics.md")));
}

TEST_F(ScoreCommandsTest, RealFeaturesAreCachedByContentAndClassifier) {
  const std::string cache = dir_->File("cache-only");
  const CommandResult first = Score(dir_->File("c1"), {"--cache", cache});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const CommandResult second = Score(dir_->File("c2"), {"--cache", cache});
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(ReadJson(dir_->File("c1/metrics.json"))["timings"]["feature_cache"], "miss");
  EXPECT_EQ(ReadJson(dir_->File("c2/metrics.json"))["timings"]["feature_cache"], "hit");
  EXPECT_EQ(ReadJson(dir_->File("c1/metrics.json"))["summary"],
            ReadJson(dir_->File("c2/metrics.json"))["summary"]);
  int files = 0;
  for (const auto& e : fs::directory_iterator(cache + "/real-features")) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  // Another split is another key: a second file, the first untouched.
  const CommandResult other = RunDsag({"metrics", "score", "--real", data_, "--split", "xsub:train",
                                       "--generated", gen_, "--classifier", dir_->File("clf.pt"),
                                       "--out", dir_->File("c3"), "--repeats", "2", "--per-class",
                                       "3", "--cache", cache});
  ASSERT_EQ(other.exit_code, 0) << other.err;
  files = 0;
  for (const auto& e : fs::directory_iterator(cache + "/real-features")) files += e.is_regular_file();
  EXPECT_EQ(files, 2);
}

TEST_F(ScoreCommandsTest, BaselineGateExitsThreeOnlyOnARegression) {
  const std::string base = dir_->File("base");
  ASSERT_EQ(Score(base).exit_code, 0);
  const CommandResult same = Score(dir_->File("g1"), {"--baseline", base + "/metrics.json"});
  EXPECT_EQ(same.exit_code, 0) << same.err;
  EXPECT_NE(same.err.find("no regression against"), std::string::npos) << same.err;
  // -q: warnings and errors only, the summary too is left out.
  const CommandResult quiet = Score(dir_->File("g1q"), {"--baseline", base + "/metrics.json", "-q"});
  EXPECT_EQ(quiet.exit_code, 0);
  EXPECT_EQ(quiet.err, "");
  EXPECT_NE(Slurp(dir_->File("g1/comparison.md")).find("no regression"), std::string::npos);

  nlohmann::json better = ReadJson(base + "/metrics.json");
  better["summary"]["fid"]["mean"] = better["summary"]["fid"]["mean"].get<double>() * 0.5;
  better["summary"]["fid"]["half_width"] = 0.0;
  {
    std::ofstream(dir_->File("better.json")) << better.dump();
  }
  const CommandResult worse = Score(dir_->File("g2"), {"--baseline", dir_->File("better.json")});
  EXPECT_EQ(worse.exit_code, 3) << worse.err;
  const std::string md = Slurp(dir_->File("g2/comparison.md"));
  EXPECT_NE(md.find("| FID ↓ |"), std::string::npos) << md;
  EXPECT_NE(md.find("**regressed**"), std::string::npos) << md;
  // A generous tolerance lets the same change pass.
  EXPECT_EQ(Score(dir_->File("g3"), {"--baseline", dir_->File("better.json"), "--tolerance", "150%"})
                .exit_code,
            0);
  // Accuracy is higher-is-better: a baseline with higher accuracy is a regression.
  nlohmann::json acc = ReadJson(base + "/metrics.json");
  acc["summary"]["accuracy"]["mean"] = 1.5;
  acc["summary"]["accuracy"]["half_width"] = 0.0;
  {
    std::ofstream(dir_->File("acc.json")) << acc.dump();
  }
  EXPECT_EQ(Score(dir_->File("g4"), {"--baseline", dir_->File("acc.json")}).exit_code, 3);
  // GITHUB_STEP_SUMMARY receives the Markdown.
  const std::string step = dir_->File("step.md");
  setenv("GITHUB_STEP_SUMMARY", step.c_str(), 1);
  EXPECT_EQ(Score(dir_->File("g5"), {"--baseline", base + "/metrics.json"}).exit_code, 0);
  unsetenv("GITHUB_STEP_SUMMARY");
  EXPECT_NE(Slurp(step).find("Comparison with the baseline"), std::string::npos);
  // Not a metrics.json: exit 1, nothing computed.
  {
    std::ofstream(dir_->File("notmetrics.json")) << "{\"a\": 1}";
  }
  const CommandResult bad = Score(dir_->File("g6"), {"--baseline", dir_->File("notmetrics.json")});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("summary"), std::string::npos) << bad.err;
  // The baseline inside --out would be overwritten: refused before any work, left as it was.
  const std::string before = Slurp(base + "/metrics.json");
  const CommandResult self = Score(base, {"--baseline", base + "/metrics.json"});
  EXPECT_EQ(self.exit_code, 1);
  EXPECT_NE(self.err.find("inputs are never overwritten"), std::string::npos) << self.err;
  EXPECT_EQ(Slurp(base + "/metrics.json"), before);
}

TEST_F(ScoreCommandsTest, SavedRealSideScoresLikeTheDatasetItCameFrom) {
  const std::string saved = dir_->File("real.npz");
  ASSERT_EQ(Score(dir_->File("s1"), {"--save-real", saved}).exit_code, 0);
  ASSERT_TRUE(fs::exists(saved));
  // Without the dataset: the same numbers (and --model, `classifier eval`'s
  // name, names the classifier here too).
  const CommandResult r = RunDsag({"metrics", "score", "--real", saved, "--generated", gen_,
                                   "--model", dir_->File("clf.pt"), "--out", dir_->File("s2"),
                                   "--repeats", "4", "--per-class", "3"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json a = ReadJson(dir_->File("s1/metrics.json"));
  const nlohmann::json b = ReadJson(dir_->File("s2/metrics.json"));
  EXPECT_EQ(a["summary"], b["summary"]);
  EXPECT_EQ(a["replications"], b["replications"]);
  EXPECT_EQ(b["inputs"]["real"]["saved_as"], saved);
  EXPECT_EQ(b["inputs"]["real"]["content_checksum"], a["inputs"]["real"]["content_checksum"]);
  // NumPy reads it: joints (N, T, values per frame), features, and the metadata as JSON.
  std::string py;
  ASSERT_EQ(RunPython("-c \"import numpy as np, json; a = np.load('" + saved +
                          "'); m = json.loads(str(a['dsag_real_meta'][0])); "
                          "print(a['joints'].shape, a['features'].shape[0], m['format'], "
                          "m['class_names'][2])\"",
                      &py),
            0)
      << py;
  EXPECT_NE(py.find("(9, 32, 156) 9 dsag-real-side shake hands"), std::string::npos) << py;
  // Never overwritten; its classifier is required; its T and length policy are fixed.
  EXPECT_EQ(Score(dir_->File("s3"), {"--save-real", saved}).exit_code, 1);
  const CommandResult no_clf = RunDsag({"metrics", "score", "--real", saved, "--generated", gen_,
                                        "--out", dir_->File("s4")});
  EXPECT_EQ(no_clf.exit_code, 1);
  EXPECT_NE(no_clf.err.find("same --classifier"), std::string::npos) << no_clf.err;
  const CommandResult t = RunDsag({"metrics", "score", "--real", saved, "--generated", gen_,
                                   "--classifier", dir_->File("clf.pt"), "--out", dir_->File("s5"),
                                   "--frames", "16"});
  EXPECT_EQ(t.exit_code, 1);
  EXPECT_NE(t.err.find("saved at T=32"), std::string::npos) << t.err;
}

TEST_F(ScoreCommandsTest, TableOfRunsInThreeFormats) {
  ASSERT_EQ(Score(dir_->File("runA")).exit_code, 0);
  ASSERT_EQ(Score(dir_->File("runB"), {"--seed", "3"}).exit_code, 0);
  const CommandResult md = RunDsag({"metrics", "table", dir_->File("runA"), dir_->File("runB/metrics.json")});
  ASSERT_EQ(md.exit_code, 0) << md.err;
  EXPECT_NE(md.out.find("| run | MMD-A ↓ | MMD-S ↓ | FID ↓ | DS ↓ | MS ↓ | Acc. ↑ |"), std::string::npos)
      << md.out;
  EXPECT_NE(md.out.find("| runA |"), std::string::npos);
  EXPECT_NE(md.out.find("| runB |"), std::string::npos);
  EXPECT_NE(md.out.find("different protocols"), std::string::npos);  // the seeds differ
  const CommandResult tex = RunDsag({"metrics", "table", "--latex", dir_->File("runA")});
  EXPECT_NE(tex.out.find("\\begin{tabular}"), std::string::npos) << tex.out;
  const CommandResult csv = RunDsag({"metrics", "table", "--csv", dir_->File("runA")});
  const nlohmann::json a = ReadJson(dir_->File("runA/metrics.json"));
  char fid[64];
  std::snprintf(fid, sizeof(fid), "%.17g", a["summary"]["fid"]["mean"].get<double>());
  EXPECT_NE(csv.out.find(fid), std::string::npos) << csv.out;
  EXPECT_EQ(RunDsag({"metrics", "table", dir_->File("clf.json")}).exit_code, 1);
}

TEST_F(ScoreCommandsTest, GeneratedDatasetAndNpyFormsScoreLikeTheNpz) {
  // The same generated set as .npy + labels + lengths.
  const formats::NpzArchive a = formats::ReadNpz(gen_);
  formats::WriteNpy(dir_->File("g.npy"), a.at("joints"));
  formats::WriteNpy(dir_->File("g_labels.npy"), a.at("labels"));
  formats::WriteNpy(dir_->File("g_lengths.npy"), a.at("lengths"));
  ASSERT_EQ(Score(dir_->File("npz")).exit_code, 0);
  const CommandResult npy = RunDsag(
      {"metrics", "score", "--real", data_, "--split", "xsub:test", "--generated", dir_->File("g.npy"),
       "--labels-generated", dir_->File("g_labels.npy"), "--lengths", dir_->File("g_lengths.npy"),
       "--classifier", dir_->File("clf.pt"), "--out", dir_->File("npy"), "--repeats", "4",
       "--per-class", "3", "--cache", dir_->File("cache")});
  ASSERT_EQ(npy.exit_code, 0) << npy.err;
  EXPECT_EQ(ReadJson(dir_->File("npz/metrics.json"))["summary"],
            ReadJson(dir_->File("npy/metrics.json"))["summary"]);
  // A generated dataset (.h5, source generated): the test split of data_ itself.
  core::Dataset d = formats::ReadDataset(data_);
  d.provenance.source = "generated";
  formats::WriteDataset(dir_->File("gen.h5"), d);
  const CommandResult h5 = RunDsag({"metrics", "score", "--real", data_, "--split", "xsub:test",
                                    "--generated", dir_->File("gen.h5"), "--classifier",
                                    dir_->File("clf.pt"), "--out", dir_->File("h5"), "--repeats",
                                    "2", "--cache", dir_->File("cache")});
  ASSERT_EQ(h5.exit_code, 0) << h5.err;
  const nlohmann::json m = ReadJson(dir_->File("h5/metrics.json"));
  EXPECT_EQ(m["inputs"]["generated"]["source"], "generated");
  EXPECT_EQ(m["classes"][0]["generated"], 6);  // every sequence of the file
  EXPECT_EQ(m["classes"][0]["real"], 3);
}

TEST_F(ScoreCommandsTest, ActionToMotionOutputScoresMmdAloneAsItIs) {
  // EricGuo5513/action-to-motion's own output: (20, 60, 72), 24 SMPL joints, y down.
  const std::string j = FixturePath("a2m/a2m_humanact12_generated_joints.npy");
  const std::string l = FixturePath("a2m/a2m_humanact12_generated_labels.npy");
  const CommandResult r = RunDsag({"metrics", "score", "--real", j, "--labels-real", l,
                                   "--generated", j, "--labels-generated", l, "--out",
                                   dir_->File("a2m"), "--repeats", "3", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json m = ReadJson(dir_->File("a2m/metrics.json"));
  EXPECT_TRUE(m["summary"].contains("mmd_a"));
  EXPECT_FALSE(m["summary"].contains("fid"));
  EXPECT_EQ(m["protocol"]["frames"], 60);
  EXPECT_EQ(m["protocol"]["values_per_frame"], 72);
  EXPECT_EQ(m["inputs"]["generated"]["topology"], "smpl24");
  EXPECT_NEAR(m["summary"]["mmd_a"]["mean"].get<double>(), 0.0, 1e-12);  // a set against itself
  EXPECT_NE(m["notes"].dump().find("no classifier"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_->File("a2m/per_class_fid.png")));
  // With a classifier of another topology: refused, naming both.
  const CommandResult clf = RunDsag({"metrics", "score", "--real", j, "--labels-real", l,
                                     "--generated", j, "--labels-generated", l, "--classifier",
                                     dir_->File("clf.pt"), "--out", dir_->File("a2m2")});
  EXPECT_EQ(clf.exit_code, 1);
  EXPECT_NE(clf.err.find("smpl24"), std::string::npos) << clf.err;
  EXPECT_NE(clf.err.find("smplh52"), std::string::npos) << clf.err;
}

TEST_F(ScoreCommandsTest, BadInputsAreRefusedWithExitOneAndNoReport) {
  WriteGenerated(data_, dir_->File("mm.npz"), 0.02, 1000.0);
  WriteGenerated(data_, dir_->File("lab.npz"), 0.02, 1.0, 5);
  struct Case {
    std::vector<std::string> args;
    std::string needle;
  };
  const std::string clf = dir_->File("clf.pt");
  const std::vector<Case> cases = {
      // Millimetres said to be metres (auto would read them as millimetres, below).
      {{"--split", "xsub:test", "--generated", dir_->File("mm.npz"), "--units", "m"}, "millimetres"},
      {{"--split", "xsub:test", "--generated", dir_->File("mm.npz"), "--units", "inch"}, "--units"},
      {{"--split", "xsub:test", "--generated", dir_->File("lab.npz")}, "label 5"},
      {{"--split", "xsub:test", "--generated", gen_, "--per-class", "100"}, "has 6 generated samples"},
      {{"--split", "xsub:test", "--generated", gen_, "--preset", "ntu"}, "300"},
      {{"--split", "nosuch:test", "--generated", gen_}, "nosuch"},
      {{"--generated", gen_}, "name the split"},
      {{"--split", "xsub:test", "--generated", data_, "--labels-generated", dir_->File("one.npy")},
       "carries its labels"},
      {{"--split", "xsub:test", "--generated", gen_, "--frames", "-1"}, "--frames"},
      {{"--split", "xsub:test", "--generated", gen_, "--out", gen_}, "is a file, not a folder"},
  };
  formats::WriteNpy(dir_->File("one.npy"), formats::NpyArray::FromInt64({1}, {0}));
  for (const Case& c : cases) {
    std::vector<std::string> args = {"metrics", "score", "--real", data_, "--classifier", clf,
                                     "--repeats", "2"};
    if (std::find(c.args.begin(), c.args.end(), "--out") == c.args.end())
      args.insert(args.end(), {"--out", dir_->File("bad")});
    args.insert(args.end(), c.args.begin(), c.args.end());
    const CommandResult r = RunDsag(args);
    EXPECT_EQ(r.exit_code, 1) << c.needle << "\n" << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir_->File("bad/metrics.json"))) << c.needle;
  }
  // --units auto (the default) reads the millimetres off the pose spread and scores
  // them as the same poses in metres.
  WriteGenerated(data_, dir_->File("m.npz"), 0.02, 1.0);
  for (const char* which : {"m", "mm"}) {
    const CommandResult r =
        RunDsag({"metrics", "score", "--real", data_, "--split", "xsub:test", "--generated",
                 dir_->File(std::string(which) + ".npz"), "--repeats", "2", "--out", dir_->File(std::string("u_") + which), "-q"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const auto read = [&](const char* which) {
    std::ifstream in(dir_->File(std::string("u_") + which + "/metrics.json"));
    return nlohmann::json::parse(in);
  };
  const auto m = read("m"), mm = read("mm");
  EXPECT_EQ(mm["inputs"]["generated"]["canonical"]["units"], "mm");
  EXPECT_EQ(mm["inputs"]["generated"]["canonical"]["units_how"], "detected");
  EXPECT_EQ(m["inputs"]["generated"]["canonical"]["units"], "m");
  EXPECT_EQ(m["inputs"]["real"]["canonical"]["units_how"], "assumed");  // a dataset
  EXPECT_NEAR(mm["summary"]["mmd_a"]["mean"].get<double>(), m["summary"]["mmd_a"]["mean"].get<double>(), 1e-4);
}

}  // namespace
}  // namespace dsag::testing
