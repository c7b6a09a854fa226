// The whole corpus: names and splits, the shipped config, determinism across
// thread counts, the output folder rules, truth.h5 and the manifest.
#include "synth/corpus.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "formats/dataset.h"
#include "formats/npy.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;

std::string SourceDir() {
  const char* root = std::getenv("DSAG_SOURCE_DIR");
  return root != nullptr ? root : ".";
}

class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = ::testing::TempDir() + "/synth_test_" + std::to_string(::getpid()) + "_" +
            std::to_string(counter++);
    fs::remove_all(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

synth::SynthOptions Tiny(int classes = 3, int per_class = 2) {
  synth::SynthOptions o;
  o.corpus.classes = classes;
  o.corpus.per_class = per_class;
  o.corpus.max_frames = 60;  // Keeps the test corpus small.
  o.corruption.spurious_probability = 0.5;
  return o;
}

core::Provenance FixedProvenance() {
  core::Provenance p;
  p.dsag_version = "test";
  p.git_sha = "test";
  p.command_line = "dsag synth (test)";
  p.created_utc = "2000-01-01T00:00:00Z";
  return p;
}

std::map<std::string, std::string> ReadTree(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    files[fs::relative(e.path(), dir).string()] = ss.str();
  }
  return files;
}

std::vector<std::vector<std::string>> ReadCsv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}

TEST(SynthPlanTest, NamesAreUniqueNtuStyleAndBothSplitsHaveBothParts) {
  const synth::SynthOptions options;  // The default 20 x 12 corpus.
  const auto classes = synth::MakeSynthClasses(options.corpus.classes);
  const auto plans = synth::PlanSynthCorpus(options, classes);
  ASSERT_EQ(plans.size(), 240u);
  const std::regex ntu("S(\\d{3})C(\\d{3})P(\\d{3})R(\\d{3})A(\\d{3})");
  std::set<std::string> names;
  int xsub[2] = {0, 0}, xset[2] = {0, 0}, front = 0;
  for (const synth::SynthSequencePlan& p : plans) {
    std::smatch m;
    ASSERT_TRUE(std::regex_match(p.name, m, ntu)) << p.name;
    EXPECT_EQ(std::stoi(m[2]), p.camera);
    EXPECT_EQ(std::stoi(m[5]), classes[p.label].source_id);
    names.insert(p.name);
    ++xsub[IsNtuTrainingPerformer(p.performer) ? 0 : 1];
    ++xset[p.setup % 2 == 0 ? 0 : 1];
    front += (p.camera == 3 && p.replication == 1) || (p.camera == 2 && p.replication == 2);
  }
  EXPECT_EQ(names.size(), 240u);
  for (int k = 0; k < 2; ++k) {
    EXPECT_GT(xsub[k], 40) << "cross-subject part " << k;
    EXPECT_GT(xset[k], 40) << "cross-setup part " << k;
  }
  EXPECT_EQ(front, 80);  // The front-facing rule keeps a third.
}

TEST(SynthConfigTest, ShippedConfigNamesEveryKnobWithItsDefault) {
  synth::SynthOptions defaults, loaded;
  formats::ConfigBinder a, b;
  synth::BindSynthOptions(&defaults, &a);
  synth::BindSynthOptions(&loaded, &b);
  // Change every value first, so a key missing from the file would show.
  b.LoadString(a.Dump(), "defaults");
  loaded.corpus.classes = 99;
  loaded.corruption.outlier_rate = 0.5;
  loaded.joblib_variant = "new";
  b.LoadFile(SourceDir() + "/configs/synth.yaml");
  EXPECT_EQ(b.Dump(), a.Dump());
  // Every bound key appears in the file.
  std::ifstream in(SourceDir() + "/configs/synth.yaml");
  std::stringstream text;
  text << in.rdbuf();
  for (const std::string& key : a.Keys()) {
    const std::string leaf = key.substr(key.rfind('.') + 1);
    EXPECT_NE(text.str().find(leaf + ":"), std::string::npos) << key;
  }
}

TEST(SynthConfigTest, RejectsUnknownKeysAndBadValues) {
  synth::SynthOptions o;
  formats::ConfigBinder b;
  synth::BindSynthOptions(&o, &b);
  EXPECT_THROW(b.LoadString("corruption:\n  outlier_rat: 0.1\n", "t"), core::InputError);
  b.LoadString("vibe:\n  joblib_variant: newest\n", "t");
  EXPECT_NE(o.Check(), "");
  o = synth::SynthOptions();
  o.corpus.classes = 121;
  EXPECT_NE(o.Check(), "");
}

TEST(SynthCorpusTest, SameSeedSameBytesWhateverTheThreadCount) {
  for (synth::SynthFormat format : {synth::SynthFormat::kExpose, synth::SynthFormat::kVibe}) {
    TempDir one, two;
    {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
      synth::WriteSynthCorpus(Tiny(), format, one.path(), false, FixedProvenance());
    }
    {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
      synth::WriteSynthCorpus(Tiny(), format, two.path(), false, FixedProvenance());
    }
    const auto a = ReadTree(one.path());
    const auto b = ReadTree(two.path());
    EXPECT_GE(a.size(), 8u);
    ASSERT_EQ(a.size(), b.size());
    for (const auto& [name, bytes] : a) {
      ASSERT_TRUE(b.count(name)) << name;
      // truth.h5 is compared by content: the HDF5 layer stores object times.
      if (name == "truth.h5") continue;
      EXPECT_TRUE(bytes == b.at(name)) << synth::SynthFormatName(format) << ": " << name << " differs";
    }
    const core::Dataset ta = formats::ReadDataset(one.path() + "/truth.h5");
    const core::Dataset tb = formats::ReadDataset(two.path() + "/truth.h5");
    ASSERT_EQ(ta.sequences.size(), tb.sequences.size());
    for (size_t i = 0; i < ta.sequences.size(); ++i) {
      ASSERT_EQ(ta.sequences[i].actors.size(), tb.sequences[i].actors.size());
      for (size_t p = 0; p < ta.sequences[i].actors.size(); ++p) {
        EXPECT_EQ(ta.sequences[i].actors[p].rotations_6d, tb.sequences[i].actors[p].rotations_6d);
        EXPECT_EQ(ta.sequences[i].actors[p].joints, tb.sequences[i].actors[p].joints);
        EXPECT_EQ(ta.sequences[i].actors[p].root, tb.sequences[i].actors[p].root);
      }
    }
  }
}

TEST(SynthCorpusTest, OtherSeedsGiveOtherMotion) {
  synth::SynthOptions a = Tiny(1, 1), b = Tiny(1, 1);
  b.corpus.seed = 1;
  const core::Dataset da = synth::MakeSynthTruth(a), db = synth::MakeSynthTruth(b);
  EXPECT_NE(da.sequences[0].actors[0].rotations_6d, db.sequences[0].actors[0].rotations_6d);
  EXPECT_EQ(da.class_names, db.class_names);  // The classes do not depend on the seed.
}

TEST(SynthCorpusTest, RefusesANonEmptyFolderUnlessForced) {
  TempDir dir;
  fs::create_directories(dir.path());
  std::ofstream(dir.path() + "/keep.txt") << "mine";
  EXPECT_THROW(synth::WriteSynthCorpus(Tiny(1, 1), synth::SynthFormat::kVibe, dir.path(), false, {}),
               core::UsageError);
  EXPECT_FALSE(fs::exists(dir.path() + "/manifest.csv"));
  // A first corpus with two sequences, then a forced one with a single other one.
  synth::SynthOptions first = Tiny(1, 2);
  synth::WriteSynthCorpus(first, synth::SynthFormat::kExpose, dir.path(), true, {});
  const auto rows = ReadCsv(dir.path() + "/manifest.csv");
  ASSERT_EQ(rows.size(), 3u);
  synth::SynthOptions second = Tiny(1, 1);
  second.corpus.seed = 5;
  synth::WriteSynthCorpus(second, synth::SynthFormat::kExpose, dir.path(), true, {});
  const auto rows2 = ReadCsv(dir.path() + "/manifest.csv");
  ASSERT_EQ(rows2.size(), 2u);
  for (size_t i = 1; i < rows.size(); ++i)
    if (rows[i][0] != rows2[1][0]) {
      EXPECT_FALSE(fs::exists(dir.path() + "/" + rows[i][0]));
    }
  EXPECT_TRUE(fs::exists(dir.path() + "/keep.txt"));  // Not ours: untouched.
  EXPECT_THROW(synth::WriteSynthCorpus(Tiny(1, 1), synth::SynthFormat::kVibe, dir.path() + "/keep.txt", true, {}),
               core::UsageError);
}

TEST(SynthCorpusTest, TruthIsAValidDatasetWithTwoActorsForPairClasses) {
  TempDir dir;
  synth::SynthOptions o = Tiny(5, 2);  // Class 4 is the first two-person class.
  const synth::SynthSummary s =
      synth::WriteSynthCorpus(o, synth::SynthFormat::kVibe, dir.path(), false, FixedProvenance());
  EXPECT_EQ(s.sequences, 10);
  EXPECT_EQ(s.files, 10);
  const formats::ValidationReport report = formats::ValidateDataset(dir.path() + "/truth.h5");
  EXPECT_TRUE(report.ok) << report.Summary();
  const core::Dataset d = formats::ReadDataset(dir.path() + "/truth.h5");
  ASSERT_EQ(d.sequences.size(), 10u);
  EXPECT_EQ(d.provenance.source, "synth");
  EXPECT_EQ(d.skeleton.Id(), "smplh52");
  const auto classes = synth::MakeSynthClasses(5);
  int64_t frames = 0;
  for (const core::Sequence& q : d.sequences) {
    EXPECT_EQ(static_cast<int>(q.actors.size()), classes[q.label].num_actors) << q.name;
    EXPECT_GE(q.num_frames, o.corpus.min_frames);
    EXPECT_LE(q.num_frames, o.corpus.max_frames);
    EXPECT_EQ(q.splits.at("cross_setup"), q.setup % 2 == 0 ? 0 : 1);
    EXPECT_EQ(q.splits.at("cross_subject"), IsNtuTrainingPerformer(q.performer) ? 0 : 1);
    for (uint8_t v : q.actors[0].valid) EXPECT_EQ(v, 1);
    frames += q.num_frames;
  }
  EXPECT_EQ(frames, s.frames);
}

TEST(SynthCorpusTest, ManifestListsEverySequenceAndItsPlantedDefects) {
  TempDir dir;
  synth::SynthOptions o = Tiny(20, 3);
  o.corpus.max_frames = 50;
  o.corruption.gap_probability = 0.5;
  const synth::SynthSummary s = synth::WriteSynthCorpus(o, synth::SynthFormat::kVibe, dir.path(), false, {});
  const auto rows = ReadCsv(dir.path() + "/manifest.csv");
  ASSERT_EQ(rows.size(), 61u);
  std::stringstream header(synth::SynthManifestHeader());
  std::vector<std::string> columns;
  for (std::string c; std::getline(header, c, ',');) columns.push_back(c);
  EXPECT_EQ(rows[0], columns);
  std::map<std::string, int> col;
  for (size_t i = 0; i < columns.size(); ++i) col[columns[i]] = static_cast<int>(i);
  const core::Dataset truth = formats::ReadDataset(dir.path() + "/truth.h5");
  std::map<std::string, int> kinds;
  int64_t detections = 0;
  for (size_t r = 1; r < rows.size(); ++r) {
    const auto& row = rows[r];
    ASSERT_EQ(row.size(), columns.size()) << r;
    const core::Sequence& q = truth.sequences[r - 1];
    EXPECT_EQ(row[col["name"]], q.name);
    EXPECT_EQ(std::stoi(row[col["frames"]]), q.num_frames);
    EXPECT_EQ(std::stoi(row[col["actors"]]), static_cast<int>(q.actors.size()));
    detections += std::stoll(row[col["detections"]]);
    const double view = std::stod(row[col["view_angle_deg"]]);
    const bool side = std::abs(view) >= o.camera.side_view_deg;
    EXPECT_EQ(row[col["side_view"]], side ? "1" : "0") << q.name;
    if (row[col["contact"]] == "1") {
      EXPECT_LT(std::stod(row[col["min_actor_distance_m"]]), 0.15);
    }
    if (q.actors.size() == 1) {
      EXPECT_EQ(row[col["min_actor_distance_m"]], "");
    }
    std::stringstream defects(row[col["defects"]]);
    for (std::string item; std::getline(defects, item, ';');) {
      std::stringstream parts(item);
      std::vector<std::string> f;
      for (std::string p; std::getline(parts, p, ':');) f.push_back(p);
      ASSERT_GE(f.size(), 4u) << item;
      ++kinds[f[0]];
      EXPECT_LE(std::stoi(f[2]), std::stoi(f[3]));
      EXPECT_LT(std::stoi(f[3]), q.num_frames);
      if (f[0] == "side_view") {
        EXPECT_TRUE(side);
      }
    }
  }
  EXPECT_EQ(detections, s.detections);
  for (const char* kind : {"side_view", "gap", "outlier", "hand_swap", "finger_twist", "spurious"})
    EXPECT_GT(kinds[kind], 0) << kind;
}

}  // namespace
}  // namespace dsag::prep
