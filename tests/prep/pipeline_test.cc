#include "prep/pipeline.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>

#include "core/error.h"
#include "formats/dataset.h"
#include "formats/npy.h"
#include "prep/compare.h"
#include "prep/default_config.h"
#include "synth/corpus.h"
#include "tests/support/test_files.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;

// Every class of the default 20 (six two-person, two of them with contact),
// one short sequence each.
synth::SynthOptions SmallCorpus() {
  synth::SynthOptions o;
  o.corpus.classes = 20;
  o.corpus.per_class = 1;
  o.corpus.seed = 3;
  o.corpus.min_frames = 40;
  o.corpus.max_frames = 70;
  return o;
}

core::Provenance FixedProvenance(const std::string& source) {
  core::Provenance p;
  p.source = source;
  p.dsag_version = "test";
  p.command_line = "dsag prep (test)";
  p.config_yaml = "test: true\n";
  p.created_utc = "2026-12-12T00:00:00Z";
  return p;
}

// The shipped config with the front-facing rule off: this corpus films every
// sequence from camera 1 in replication 1, which the release rule rejects.
PrepOptions TestOptions(const std::string& source) {
  PrepOptions o;
  formats::ConfigBinder b;
  o.Bind(&b);
  b.LoadString(DefaultPrepConfig(), "built-in");
  o.Finalize("built-in");
  o.source = source;
  o.filters.front_facing_mode = "off";
  return o;
}

std::string Bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

class PrepPipelineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    for (const char* format : {"expose", "vibe"})
      synth::WriteSynthCorpus(SmallCorpus(), synth::ParseSynthFormat(format), dir_->File(format), false,
                       FixedProvenance("synth"));
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string Corpus(const std::string& format) { return dir_->File(format); }

  PrepReport Run(const std::string& format, const std::string& out, const PrepOptions& options,
                 bool resume = false, int shard = 1, int shards = 1, int64_t stop_after = -1,
                 const std::string& root = "") {
    PrepInput input;
    input.root = root.empty() ? Corpus(format) : root;
    input.shard_index = shard;
    input.shard_count = shards;
    input.stop_after = stop_after;
    return RunPrep(input, options, out, resume, FixedProvenance(format));
  }

  static testing::TempDir* dir_;
  testing::TempDir scratch_;
};
testing::TempDir* PrepPipelineTest::dir_ = nullptr;

TEST_F(PrepPipelineTest, ExposeCorpusComesOutTrackedRefinedAndCloseToTheTruth) {
  const std::string out = scratch_.File("expose.h5");
  const PrepReport r = Run("expose", out, TestOptions("expose"));
  // The two contact classes (A052 push, A058 handshake) are not kept.
  EXPECT_EQ(r.videos, 20);
  EXPECT_EQ(r.sequences, 18);
  EXPECT_EQ(r.rejects_by_reason.at("class_not_kept"), 2);
  EXPECT_EQ(r.internal_errors, 0);
  EXPECT_FALSE(fs::exists(out + ".journal"));

  const core::Dataset d = formats::ReadDataset(out);
  EXPECT_EQ(d.class_names.size(), 104u);
  EXPECT_EQ(d.provenance.source, "expose");
  for (const core::Sequence& s : d.sequences) {
    const auto ntu = ParseNtuName(s.name);
    ASSERT_TRUE(ntu);
    EXPECT_EQ(d.class_source_ids[s.label], ntu->action) << s.name;
    const bool two = (ntu->action >= 50 && ntu->action <= 60) || ntu->action >= 106;
    EXPECT_EQ(s.actors.size(), two ? 2u : 1u) << s.name;
    EXPECT_EQ(s.setup, ntu->setup);
    EXPECT_EQ(s.splits.count("cross_subject"), 1u);
    EXPECT_EQ(s.splits.count("cross_setup"), 1u);
    for (const char* column :
         {"filter_detections", "filter_longest_gap_frames", "filter_outlier_fraction",
          "filter_facing_angle_deg", "filter_no_fingers", "refine_status"})
      EXPECT_EQ(s.columns.count(column), 1u) << s.name << " " << column;
    EXPECT_EQ(s.columns.at("filter_no_fingers"), 0.0);
    EXPECT_EQ(s.columns.count("filter_min_actor_distance_m"), s.actors.size() == 2 ? 1u : 0u);
  }

  const CompareReport c = CompareDatasets(Corpus("expose") + "/truth.h5", out);
  EXPECT_EQ(c.matched, 18);
  EXPECT_EQ(c.missing, 2);
  EXPECT_GE(c.actor_assignment_accuracy, 0.99);
  // Raw estimates are ~80 mm off (refine_bench); refined ~30 mm.
  EXPECT_LT(c.errors.mpjpe_mm, 40.0);
  EXPECT_LT(c.errors.accel_error_mm, 8.0);
  EXPECT_LT(c.errors.finger_off_axis_deg, 0.5);
}

TEST_F(PrepPipelineTest, UnrefinedOutputIsTheEstimateItself) {
  PrepOptions o = TestOptions("expose");
  o.refine = false;
  const std::string out = scratch_.File("raw.h5");
  Run("expose", out, o);
  const CompareReport c = CompareDatasets(Corpus("expose") + "/truth.h5", out);
  EXPECT_GE(c.actor_assignment_accuracy, 0.99);
  EXPECT_GT(c.errors.mpjpe_mm, 50.0);  // The synth noise, unsmoothed.
  EXPECT_GT(c.errors.accel_error_mm, 50.0);
  const core::Dataset d = formats::ReadDataset(out);
  for (const core::Sequence& s : d.sequences) EXPECT_EQ(s.columns.count("refine_status"), 0u);
}

TEST_F(PrepPipelineTest, VibeCorpusHasBodiesAndTheNoFingersFlag) {
  const std::string out = scratch_.File("vibe.h5");
  const PrepReport r = Run("vibe", out, TestOptions("vibe"));
  EXPECT_GE(r.sequences, 15);
  const core::Dataset d = formats::ReadDataset(out);
  for (const core::Sequence& s : d.sequences) EXPECT_EQ(s.columns.at("filter_no_fingers"), 1.0);
  const CompareReport c = CompareDatasets(Corpus("vibe") + "/truth.h5", out);
  EXPECT_GE(c.actor_assignment_accuracy, 0.99);
  EXPECT_LT(c.errors.body_mpjpe_mm, 30.0);
}

TEST_F(PrepPipelineTest, SameBytesWhateverTheThreadCount) {
  std::string bytes[2];
  for (int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    const std::string out = scratch_.File("t" + std::to_string(threads) + ".h5");
    Run("expose", out, TestOptions("expose"));
    bytes[threads - 1] = Bytes(out);
  }
  EXPECT_FALSE(bytes[0].empty());
  EXPECT_EQ(bytes[0], bytes[1]);
}

TEST_F(PrepPipelineTest, ResumedRunWritesTheSameFileAsAnUninterruptedOne) {
  const PrepOptions o = TestOptions("expose");
  const std::string whole = scratch_.File("whole.h5"), resumed = scratch_.File("resumed.h5");
  Run("expose", whole, o);
  const PrepReport first = Run("expose", resumed, o, false, 1, 1, /*stop_after=*/7);
  EXPECT_TRUE(first.stopped);
  EXPECT_FALSE(fs::exists(resumed));
  EXPECT_TRUE(fs::exists(resumed + ".journal"));
  const PrepReport second = Run("expose", resumed, o, /*resume=*/true);
  EXPECT_FALSE(second.stopped);
  EXPECT_EQ(second.resumed, 7);
  EXPECT_EQ(Bytes(whole), Bytes(resumed));
}

TEST_F(PrepPipelineTest, ResumeRefusesAJournalOfAnotherConfiguration) {
  const std::string out = scratch_.File("r.h5");
  Run("expose", out, TestOptions("expose"), false, 1, 1, 3);
  PrepInput input;
  input.root = Corpus("expose");
  core::Provenance other = FixedProvenance("expose");
  other.config_yaml = "something: else\n";
  EXPECT_THROW(RunPrep(input, TestOptions("expose"), out, true, other), core::UsageError);
  // Without resume the journal is started over.
  const PrepReport r = RunPrep(input, TestOptions("expose"), out, false, other);
  EXPECT_EQ(r.resumed, 0);
  EXPECT_EQ(r.sequences, 18);
}

TEST_F(PrepPipelineTest, ShardsMergeIntoWhatOneRunWrites) {
  const PrepOptions o = TestOptions("expose");
  const std::string whole = scratch_.File("whole.h5");
  Run("expose", whole, o);
  std::vector<std::string> shards;
  int64_t videos = 0;
  for (int k = 1; k <= 3; ++k) {
    shards.push_back(scratch_.File("shard" + std::to_string(k) + ".h5"));
    videos += Run("expose", shards.back(), o, false, k, 3).videos;
  }
  EXPECT_EQ(videos, 20);
  const std::string merged = scratch_.File("merged.h5");
  core::Provenance p = FixedProvenance("");
  const MergeReport m = MergeDatasets({shards[2], shards[0], shards[1]}, merged, p);
  EXPECT_EQ(m.sequences, 18);
  core::Dataset a = formats::ReadDataset(whole), b = formats::ReadDataset(merged);
  ASSERT_EQ(a.sequences.size(), b.sequences.size());
  for (size_t i = 0; i < a.sequences.size(); ++i) {
    const core::Sequence &x = a.sequences[i], &y = b.sequences[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.columns, y.columns);
    ASSERT_EQ(x.actors.size(), y.actors.size());
    for (size_t q = 0; q < x.actors.size(); ++q) {
      EXPECT_EQ(x.actors[q].joints, y.actors[q].joints);
      EXPECT_EQ(x.actors[q].rotations_6d, y.actors[q].rotations_6d);
      EXPECT_EQ(x.actors[q].valid, y.actors[q].valid);
    }
  }
  ASSERT_EQ(a.rejects.size(), b.rejects.size());
  for (size_t i = 0; i < a.rejects.size(); ++i) EXPECT_EQ(a.rejects[i].name, b.rejects[i].name);
  EXPECT_EQ(b.provenance.config_yaml, a.provenance.config_yaml);
  // The same shard twice repeats names.
  EXPECT_THROW(MergeDatasets({shards[0], shards[0]}, scratch_.File("bad.h5"), p), core::InputError);
}

std::map<std::string, int64_t> VideoRejects(const core::Dataset& d) {
  std::map<std::string, int64_t> out;
  for (const core::Reject& r : d.rejects)
    if (r.name.find('/') == std::string::npos) ++out[r.reason];
  return out;
}

TEST_F(PrepPipelineTest, EveryFilterRejectsWithItsReasonAndMeasuredValues) {
  struct Case {
    const char* reason;
    std::function<void(PrepOptions*)> set;
  };
  const std::vector<Case> cases = {
      {"too_short",
       [](PrepOptions* o) {
         o->filters.min_frames = 1000;
         o->filters.max_frames = 2000;
       }},
      {"too_long",
       [](PrepOptions* o) {
         o->filters.min_frames = 10;
         o->filters.max_frames = 50;
       }},
      {"gap", [](PrepOptions* o) { o->filters.max_gap_frames = 0; }},
      {"low_quality", [](PrepOptions* o) { o->filters.max_outlier_fraction = 0.0; }},
      {"not_front_facing", [](PrepOptions* o) { o->filters.front_facing_mode = "release"; }},
      {"not_front_facing", [](PrepOptions* o) { o->filters.front_facing_mode = "geometric"; }},
      {"contact", [](PrepOptions* o) { o->classes.select = "all"; }},
      {"bad_skeleton", [](PrepOptions* o) { o->filters.max_bone_length_m = 0.05; }},
  };
  for (const Case& c : cases) {
    PrepOptions o = TestOptions("expose");
    o.refine = false;
    c.set(&o);
    const std::string out = scratch_.File(std::string(c.reason) + ".h5");
    const PrepReport r = Run("expose", out, o);
    const core::Dataset d = formats::ReadDataset(out);
    const auto reasons = VideoRejects(d);
    ASSERT_GT(reasons.count(c.reason), 0u) << c.reason;
    // too_long is decided before anything is measured; the others list it all.
    const std::string words =
        c.reason == std::string("too_long") ? "filters.max_frames" : "measured: frames ";
    for (const core::Reject& x : d.rejects)
      if (x.reason == c.reason) {
        EXPECT_NE(x.detail.find(words), std::string::npos) << x.detail;
      }
    EXPECT_EQ(r.internal_errors, 0);
  }
}

TEST_F(PrepPipelineTest, TheTrackerDropsAreRowsOfTheirOwn) {
  const std::string out = scratch_.File("drops.h5");
  Run("expose", out, TestOptions("expose"));
  const core::Dataset d = formats::ReadDataset(out);
  int64_t dropped = 0, rows = 0;
  for (const core::Sequence& s : d.sequences) dropped += s.columns.at("filter_dropped_tracks");
  for (const core::Reject& r : d.rejects)
    if (r.name.find("/track ") != std::string::npos) {
      ++rows;
      EXPECT_TRUE(r.reason == "short_track" || r.reason == "not_actor") << r.reason;
      EXPECT_NE(r.detail.find("detections"), std::string::npos);
    }
  EXPECT_GT(dropped, 0);  // The corpus plants bystanders.
  EXPECT_EQ(rows, dropped);
}

TEST_F(PrepPipelineTest, TwoActorsAreOrderedLeftToRightInTheImage) {
  const std::string out = scratch_.File("order.h5");
  Run("expose", out, TestOptions("expose"));
  const core::Dataset d = formats::ReadDataset(out);
  int pairs = 0;
  for (const core::Sequence& s : d.sequences) {
    if (s.actors.size() != 2) continue;
    ++pairs;
    // The output frame keeps the camera's x (image right), camera at the
    // origin: compare x / depth, the image coordinate.
    double u[2] = {0, 0};
    int n = 0;
    for (int t = 0; t < s.num_frames; ++t) {
      if (!s.actors[0].valid[t] || !s.actors[1].valid[t]) continue;
      for (int p = 0; p < 2; ++p) u[p] += s.actors[p].root[3 * t] / -s.actors[p].root[3 * t + 2];
      ++n;
    }
    ASSERT_GT(n, 0) << s.name;
    EXPECT_LT(u[0], u[1]) << s.name;
  }
  EXPECT_GE(pairs, 3);
}

TEST_F(PrepPipelineTest, BodyModelGivesTheRestSkeleton) {
  PrepOptions o = TestOptions("expose");
  o.refine = false;
  o.rest_offsets = "body_model";
  o.body_model = testing::FixturePath("body_model/tiny_smplx.npz");
  o.filters.max_bone_length_m = 100;  // The fixture model is not human-sized.
  const std::string out = scratch_.File("body.h5");
  EXPECT_EQ(Run("expose", out, o).sequences, 18);
  const BodyModel model = LoadBodyModel(o.body_model);
  const core::Dataset d = formats::ReadDataset(out);
  // Each actor's rest skeleton is the model's at the actor's betas (constant
  // per person in the synth corpus, so their mean is one file's value).
  int checked = 0;
  for (const core::Sequence& s : d.sequences) {
    if (s.actors.size() != 1) continue;
    bool found = false;
    for (const auto& e : fs::recursive_directory_iterator(Corpus("expose") + "/" + s.name)) {
      if (e.path().extension() != ".npz" || found) continue;
      const std::vector<double> betas =
          formats::ReadNpzMember(e.path().string(), "betas").ToDouble();
      const std::vector<double> want = RestOffsetsFromBetas(model, betas.data(), 10);
      double worst = 0;
      for (size_t k = 0; k < want.size(); ++k)
        worst = std::max(worst, std::abs(want[k] - s.actors[0].rest_offsets[k]));
      found = worst < 1e-5;
    }
    EXPECT_TRUE(found) << s.name;
    ++checked;
  }
  EXPECT_GE(checked, 10);
}

TEST_F(PrepPipelineTest, VibeFilesThatCannotBeReadAreRejectedAndTheRunGoesOn) {
  testing::TempDir root;
  fs::copy(Corpus("vibe"), root.path(), fs::copy_options::recursive);
  std::vector<std::string> videos;
  for (const auto& e : fs::directory_iterator(root.path()))
    if (e.is_directory()) videos.push_back(e.path().filename().string());
  std::sort(videos.begin(), videos.end());
  const std::string truncated = videos[0], corrupt = videos[1];
  const std::string a = root.path() + "/" + truncated + "/vibe_output.pkl";
  fs::resize_file(a, fs::file_size(a) / 3);
  {
    std::ofstream(root.path() + "/" + corrupt + "/vibe_output.pkl", std::ios::binary)
        << "not a pickle at all";
  }
  const std::string out = scratch_.File("vibe_bad.h5");
  const PrepReport r = Run("vibe", out, TestOptions("vibe"), false, 1, 1, -1, root.path());
  const core::Dataset d = formats::ReadDataset(out);
  std::map<std::string, std::string> reason;
  for (const core::Reject& x : d.rejects) reason[x.name] = x.reason;
  EXPECT_EQ(reason[truncated], "bad_input");
  EXPECT_EQ(reason[corrupt], "bad_input");
  EXPECT_GE(r.sequences, 13);
  EXPECT_EQ(r.internal_errors, 0);
}

TEST_F(PrepPipelineTest, ManifestNamesClassesAndFindsWhatIsMissingOrExtra) {
  testing::TempDir root;
  std::vector<std::string> videos;
  for (const auto& e : fs::directory_iterator(Corpus("expose")))
    if (e.is_directory()) videos.push_back(e.path().filename().string());
  std::sort(videos.begin(), videos.end());
  // Folders renamed "clip <i>"; the manifest maps them back, lists one folder
  // that is not there, leaves one out and gives a single-person video a
  // two-person class.
  fs::create_directories(root.File("in"));
  std::ofstream m(root.File("m.csv"));
  m << "folder,name,source_id\n";
  int single = -1;
  for (size_t i = 0; i < videos.size(); ++i) {
    const std::string folder = "clip " + std::to_string(i);
    fs::copy(Corpus("expose") + "/" + videos[i], root.File("in/" + folder),
             fs::copy_options::recursive);
    const int action = ParseNtuName(videos[i])->action;
    if (i == 0) continue;  // Not listed.
    if (single < 0 && action < 50) {
      single = static_cast<int>(i);
      m << folder << ",two_" << videos[i] << ",59\n";
      continue;
    }
    m << folder << "," << videos[i] << "," << action << "\n";
  }
  m << "nowhere,S001C001P001R001A001,1\n";
  m.close();
  PrepInput input;
  input.root = root.File("in");
  input.manifest = root.File("m.csv");
  PrepOptions o = TestOptions("expose");
  o.refine = false;
  const PrepReport r = RunPrep(input, o, scratch_.File("m.h5"), false, FixedProvenance("expose"));
  const core::Dataset d = formats::ReadDataset(scratch_.File("m.h5"));
  const auto reasons = VideoRejects(d);
  EXPECT_EQ(reasons.at("not_in_manifest"), 1);
  EXPECT_EQ(reasons.at("missing_video"), 1);
  EXPECT_EQ(reasons.at("missing_actor"), 1);
  EXPECT_EQ(r.internal_errors, 0);
  // The others keep the names the manifest gives and the NTU ids in them.
  for (const core::Sequence& s : d.sequences) EXPECT_TRUE(ParseNtuName(s.name)) << s.name;
}

TEST_F(PrepPipelineTest, FoldersGivingOneNameKeepTheFirstAndRejectTheOthers) {
  testing::TempDir root;
  fs::copy(Corpus("expose"), root.path(), fs::copy_options::recursive);
  std::vector<std::string> videos;
  for (const auto& e : fs::directory_iterator(root.path()))
    if (e.is_directory()) videos.push_back(e.path().filename().string());
  std::sort(videos.begin(), videos.end());
  // Same NTU name with a suffix, twice: three folders, one sequence.
  for (const char* suffix : {"_rgb", "_rgb2"})
    fs::copy(root.File(videos[5]), root.File(videos[5] + suffix), fs::copy_options::recursive);
  const std::string out = scratch_.File("dup.h5");
  const PrepReport r = Run("expose", out, TestOptions("expose"), false, 1, 1, -1, root.path());
  EXPECT_EQ(r.sequences, 18);
  EXPECT_EQ(r.rejects_by_reason.at("duplicate_name"), 2);
  EXPECT_EQ(r.internal_errors, 0);
}

TEST_F(PrepPipelineTest, OutputInsideTheInputFolderResumesToTheSameBytes) {
  testing::TempDir root;
  fs::copy(Corpus("expose"), root.path(), fs::copy_options::recursive);
  const PrepOptions o = TestOptions("expose");
  const std::string out = root.File("out.h5");
  Run("expose", out, o, false, 1, 1, -1, root.path());
  const std::string whole = Bytes(out);
  fs::remove(out);
  EXPECT_TRUE(Run("expose", out, o, false, 1, 1, 4, root.path()).stopped);
  const PrepReport r = Run("expose", out, o, true, 1, 1, -1, root.path());
  EXPECT_EQ(r.videos, 20);  // The journal folder is no video.
  EXPECT_TRUE(Bytes(out) == whole);
}

// The files NumPy and joblib themselves wrote (scripts/make_prep_fixtures.py),
// through the whole pipeline: tiny, so the length and track minimums are
// lowered and refinement is left out.
TEST_F(PrepPipelineTest, RunsOnFilesWrittenByNumpyAndJoblib) {
  PrepOptions o = TestOptions("expose");
  o.refine = false;
  o.filters.min_frames = 1;
  o.tracking.min_track_frames = 1;
  o.filters.max_bone_length_m = 1e6;  // The fixtures' joints follow formulas, not bodies.
  o.filters.max_outlier_fraction = 1.0;
  PrepInput input;
  input.root = testing::FixturePath("expose");
  const std::string out = scratch_.File("numpy.h5");
  const PrepReport r = RunPrep(input, o, out, false, FixedProvenance("expose"));
  ASSERT_EQ(r.sequences, 1);
  const core::Dataset d = formats::ReadDataset(out);
  const core::Sequence& s = d.sequences[0];
  EXPECT_EQ(s.name, "S001C002P003R001A010");
  EXPECT_EQ(s.num_frames, 3);
  EXPECT_EQ(s.columns.at("filter_detections"), 4);  // Frames 0, 1 (two people), 2.
  EXPECT_EQ(s.columns.at("filter_tracks"), 2);
  EXPECT_EQ(d.rejects.size(), 1u);  // The second person, seen once.
  EXPECT_EQ(d.rejects[0].name, "S001C002P003R001A010/track 1");

  // VIBE's two tracks, every detection read from the joblib file. Its
  // formula joints give no human height, so the rest skeleton is the body
  // model's; with the template the video is a bad_input reject.
  testing::TempDir root;
  fs::create_directories(root.File("clip"));
  fs::copy_file(testing::FixturePath("vibe/vibe_output.pkl"), root.File("clip/vibe_output.pkl"));
  std::ofstream(root.File("m.csv")) << "folder,name,source_id\nclip,S001C001P001R001A010,10\n";
  PrepOptions v = o;
  v.source = "vibe";
  input.root = root.path();
  input.manifest = root.File("m.csv");
  const PrepReport bad =
      RunPrep(input, v, scratch_.File("height.h5"), false, FixedProvenance("vibe"));
  EXPECT_EQ(bad.rejects_by_reason.at("bad_input"), 1);
  v.rest_offsets = "body_model";
  v.body_model = testing::FixturePath("body_model/tiny_smplx.npz");
  const PrepReport rv =
      RunPrep(input, v, scratch_.File("joblib.h5"), false, FixedProvenance("vibe"));
  ASSERT_EQ(rv.sequences, 1);
  const core::Dataset dv = formats::ReadDataset(scratch_.File("joblib.h5"));
  EXPECT_EQ(dv.sequences[0].columns.at("filter_detections"), 7);  // 4 + 3 rows.
  EXPECT_EQ(dv.sequences[0].columns.at("filter_no_fingers"), 1);
}

// ---------------------------------------------------------------- bad input

// A copy of the ExPose corpus with one damage of each kind the issue lists.
class PrepBadInputTest : public PrepPipelineTest {
 protected:
  static void SetUpTestSuite() {
    PrepPipelineTest::SetUpTestSuite();
    bad_ = new testing::TempDir();
    const std::string root = bad_->File("corpus");
    fs::copy(Corpus("expose"), root, fs::copy_options::recursive);
    std::vector<std::string> videos;
    for (const auto& e : fs::directory_iterator(root))
      if (e.is_directory()) videos.push_back(e.path().filename().string());
    std::sort(videos.begin(), videos.end());
    // Keep only single-person videos for the damages, in a fixed order.
    std::vector<std::string> single;
    for (const std::string& v : videos)
      if (ParseNtuName(v)->action < 50) single.push_back(v);
    ASSERT_GE(single.size(), 9u);
    auto files = [&](const std::string& video) {
      std::vector<std::string> out;
      for (const auto& e : fs::recursive_directory_iterator(root + "/" + video))
        if (e.path().extension() == ".npz") out.push_back(e.path().string());
      std::sort(out.begin(), out.end());
      return out;
    };
    auto edit = [&](const std::string& path, const std::function<void(formats::NpzArchive*)>& f) {
      formats::NpzReadOptions o;
      o.skip_object_arrays = true;
      formats::NpzArchive a = formats::ReadNpz(path, o);
      f(&a);
      formats::WriteNpz(path, a, true);
    };
    // Rejects name a file by its path within the video folder.
    const auto name_of = [&](const std::string& path) {
      const fs::path p(path);
      return (p.parent_path().filename() / p.filename()).string();
    };
    // 0: a truncated archive; 1: a corrupt one.
    {
      const std::string f = files(single[0])[3];
      fs::resize_file(f, fs::file_size(f) / 2);
      damaged_["truncated"] = single[0] + "/" + name_of(f);
    }
    {
      const std::string f = files(single[1])[4];
      std::fstream io(f, std::ios::in | std::ios::out | std::ios::binary);
      io.seekp(0);
      io.write("garbage!garbage!", 16);
      damaged_["corrupt"] = single[1] + "/" + name_of(f);
    }
    // 2: a missing key; 3: a wrong shape; 4: NaN; 5: not orthonormal.
    {
      const std::string f = files(single[2])[5];
      edit(f, [](formats::NpzArchive* a) {
        a->erase("full_pose");
        a->erase("body_pose");
      });
      damaged_["missing_key"] = single[2] + "/" + name_of(f);
    }
    {
      const std::string f = files(single[3])[5];
      edit(f, [](formats::NpzArchive* a) { a->at("transl").shape = {3, 1}; });
      damaged_["bad_shape"] = single[3] + "/" + name_of(f);
    }
    {
      const std::string f = files(single[4])[6];
      edit(f, [](formats::NpzArchive* a) {
        float* v = reinterpret_cast<float*>(a->at("full_pose").data.data());
        v[9 * 5 + 4] = std::nanf("");
      });
      damaged_["nan"] = single[4] + "/" + name_of(f);
    }
    {
      const std::string f = files(single[5])[6];
      edit(f, [](formats::NpzArchive* a) {
        float* v = reinterpret_cast<float*>(a->at("full_pose").data.data());
        for (int k = 0; k < 9; ++k) v[9 * 7 + k] *= 1.5f;
      });
      damaged_["not_orthonormal"] = single[5] + "/" + name_of(f);
    }
    // 6: duplicate frame numbers: one image's detection again under another
    // image name with the same frame number.
    {
      const std::string f = files(single[6])[0];
      const fs::path folder = fs::path(f).parent_path();
      const std::string stem = folder.filename().string();  // <image>_<idx>
      const std::string image = stem.substr(0, stem.rfind('_'));
      const std::string other = image.substr(0, image.rfind('.')) + ".png_999";
      fs::create_directories(folder.parent_path() / other);
      fs::copy_file(f, folder.parent_path() / other / (other + "_params.npz"));
      damaged_["duplicate"] = single[6];
    }
    // 7: every file of a video unusable.
    for (const std::string& f : files(single[7])) fs::resize_file(f, 10);
    damaged_["all_bad"] = single[7];
    // 8: an empty video folder; 9: an unknown class id.
    fs::create_directories(root + "/S001C001P001R001A000");
    damaged_["empty"] = "S001C001P001R001A000";
    fs::create_directories(root + "/S001C001P001R001A121");
    fs::copy(root + "/" + single[8], root + "/S001C001P001R001A121", fs::copy_options::recursive);
    damaged_["unknown_class"] = "S001C001P001R001A121";
    damaged_["intact"] = single[8];

    out_ = bad_->File("out.h5");
    PrepInput input;
    input.root = root;
    report_ = RunPrep(input, TestOptions("expose"), out_, false, FixedProvenance("expose"));
    dataset_ = formats::ReadDataset(out_);
  }
  static void TearDownTestSuite() {
    delete bad_;
    PrepPipelineTest::TearDownTestSuite();
  }

  static const core::Reject* FindReject(const std::string& name) {
    for (const core::Reject& r : dataset_.rejects)
      if (r.name == name) return &r;
    return nullptr;
  }
  static bool HasSequence(const std::string& name) {
    for (const core::Sequence& s : dataset_.sequences)
      if (s.name == name) return true;
    return false;
  }
  static void ExpectFileReject(const char* kind, const char* reason, const char* words) {
    const std::string name = damaged_.at(kind);
    const core::Reject* r = FindReject(name);
    ASSERT_NE(r, nullptr) << name;
    EXPECT_EQ(r->reason, reason) << r->detail;
    EXPECT_NE(r->detail.find(words), std::string::npos) << r->detail;
    // The rest of the video goes on.
    EXPECT_TRUE(HasSequence(name.substr(0, name.find('/')))) << name;
  }

  static testing::TempDir* bad_;
  static std::map<std::string, std::string> damaged_;
  static std::string out_;
  static PrepReport report_;
  static core::Dataset dataset_;
};
testing::TempDir* PrepBadInputTest::bad_ = nullptr;
std::map<std::string, std::string> PrepBadInputTest::damaged_;
std::string PrepBadInputTest::out_;
PrepReport PrepBadInputTest::report_;
core::Dataset PrepBadInputTest::dataset_;

TEST_F(PrepBadInputTest, TruncatedArchiveIsRecordedAndTheVideoGoesOn) {
  ExpectFileReject("truncated", "bad_file", "_params.npz");
}

TEST_F(PrepBadInputTest, CorruptArchiveIsRecordedAndTheVideoGoesOn) {
  ExpectFileReject("corrupt", "bad_file", "_params.npz");
}

TEST_F(PrepBadInputTest, MissingKeyIsRecordedAndTheVideoGoesOn) {
  ExpectFileReject("missing_key", "missing_key", "missing key");
}

TEST_F(PrepBadInputTest, WrongShapeIsRecordedAndTheVideoGoesOn) {
  ExpectFileReject("bad_shape", "bad_shape", "transl");
}

TEST_F(PrepBadInputTest, NanRotationIsRecordedAndTheVideoGoesOn) {
  ExpectFileReject("nan", "bad_rotation", "full_pose");
}

TEST_F(PrepBadInputTest, NonOrthonormalRotationIsRecordedAndTheVideoGoesOn) {
  ExpectFileReject("not_orthonormal", "bad_rotation", "full_pose");
}

TEST_F(PrepBadInputTest, DuplicateFrameNumberIsRecordedAndTheVideoGoesOn) {
  const std::string video = damaged_.at("duplicate");
  bool found = false;
  for (const core::Reject& r : dataset_.rejects)
    if (r.name.rfind(video + "/", 0) == 0 && r.reason == "duplicate_frame") found = true;
  EXPECT_TRUE(found);
  EXPECT_TRUE(HasSequence(video));
}

TEST_F(PrepBadInputTest, VideoWithEveryFileBadIsRejectedWithEachFile) {
  const std::string video = damaged_.at("all_bad");
  const core::Reject* r = FindReject(video);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->reason, "empty_video");
  int files = 0;
  for (const core::Reject& q : dataset_.rejects)
    files += q.name.rfind(video + "/", 0) == 0 && q.reason == "bad_file";
  EXPECT_GT(files, 10);
  EXPECT_FALSE(HasSequence(video));
}

TEST_F(PrepBadInputTest, EmptyFolderAndUnknownClassAreRejected) {
  const core::Reject* empty = FindReject(damaged_.at("empty"));
  ASSERT_NE(empty, nullptr);
  // A000 is no class of the table: the class is checked before reading.
  EXPECT_EQ(empty->reason, "unknown_class");
  const core::Reject* unknown = FindReject(damaged_.at("unknown_class"));
  ASSERT_NE(unknown, nullptr);
  EXPECT_EQ(unknown->reason, "unknown_class");
  EXPECT_NE(unknown->detail.find("121"), std::string::npos);
}

TEST_F(PrepBadInputTest, TheRunGoesOnAndCountsEveryReject) {
  EXPECT_TRUE(HasSequence(damaged_.at("intact")));
  EXPECT_EQ(report_.internal_errors, 0);
  EXPECT_EQ(report_.rejects, static_cast<int64_t>(dataset_.rejects.size()));
  int64_t sum = 0;
  for (const auto& [reason, count] : report_.rejects_by_reason) sum += count;
  EXPECT_EQ(sum, report_.rejects);
  // 20 synth videos + the two added folders; two contact classes and three
  // rejected videos are out.
  EXPECT_EQ(report_.videos, 22);
  EXPECT_EQ(report_.sequences, 17);
}

TEST_F(PrepPipelineTest, EmptyVideoFolderOfAKnownClassIsAnEmptyVideo) {
  testing::TempDir root;
  fs::create_directories(root.File("S001C001P001R001A001"));
  PrepInput input;
  input.root = root.path();
  const PrepReport r = RunPrep(input, TestOptions("expose"), scratch_.File("e.h5"), false,
                               FixedProvenance("expose"));
  EXPECT_EQ(r.sequences, 0);
  EXPECT_EQ(r.rejects_by_reason.at("empty_video"), 1);
}

}  // namespace
}  // namespace dsag::prep
