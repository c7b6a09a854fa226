// Interop with h5py, the reader our users have: files we write must read in
// h5py with the documented dtypes and values, and files h5py writes in the
// same schema must read here. Both sides compute every value from the formula
// below, mirrored in tests/formats/h5py_check.py.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include "core/skeleton.h"
#include "formats/dataset.h"

namespace dsag::formats {
namespace {

namespace fs = std::filesystem;

const std::vector<std::pair<int, int>> kShapes = {{5, 1}, {12, 2}, {1, 1}, {9, 2}};

float Joint(int s, int t, int p, int j, int c) {
  return static_cast<float>(((s * 131 + t * 31 + p * 17 + j * 7 + c * 3) % 2001 - 1000) / 64.0);
}
float Root(int s, int t, int p, int c) {
  return static_cast<float>(((s * 37 + t * 11 + p * 5 + c) % 501 - 250) / 32.0);
}
float Rotation(int s, int t, int p, int j, int c) {
  return static_cast<float>(((s * 17 + t * 13 + p * 11 + j * 5 + c) % 129 - 64) / 64.0);
}
uint8_t Valid(int s, int t, int p) { return (s + t + p) % 4 == 3 ? 0 : 1; }
float Rest(int s, int p, int j, int c) {
  return static_cast<float>(((s * 7 + p * 3 + j * 2 + c) % 61 - 30) / 128.0);
}

core::Dataset FormulaDataset() {
  core::Dataset d;
  d.skeleton = core::MakeSkeleton(core::Topology::kSmpl24);
  const int J = d.skeleton.num_joints();
  d.class_names = {"drink water", "eat meal", "hand waving"};
  d.class_source_ids = {1, 2, 23};
  d.rejects = {{"S005C001P001R001A050", "contact", "min hand distance 0.02 m < 0.05 m"}};
  d.provenance.dsag_version = "0.1.0";
  d.provenance.git_sha = "0123456789ab";
  d.provenance.command_line = "dsag synth --seed 7";
  d.provenance.config_yaml = "seed: 7\nclasses: [1, 2, 23]\n";
  d.provenance.created_utc = "2026-12-12T05:00:00Z";
  d.provenance.source = "synth";
  for (int s = 0; s < static_cast<int>(kShapes.size()); ++s) {
    core::Sequence q;
    char name[64];
    std::snprintf(name, sizeof(name), "S%03dC001P%03dR%03dA%03d", s + 1, s + 10, s % 2 + 1,
                  s % 3 + 1);
    q.name = name;
    q.label = s % 3;
    q.num_frames = kShapes[s].first;
    q.fps = s % 2 == 0 ? 30.0 : 25.0;
    q.setup = s + 1;
    q.camera = s == 2 ? -1 : 1 + s % 3;
    q.performer = s + 10;
    q.replication = s % 2 + 1;
    q.splits["cs"] = static_cast<uint8_t>(s % 2);
    if (s != 1) q.splits["cv"] = static_cast<uint8_t>((s + 1) % 2);
    if (s != 2) q.columns["refine_jitter"] = 0.5 * s;
    q.columns["filter_contact_m"] = 0.25 * s;
    if (s != 1) q.columns["refine_status"] = s % 3;
    for (int p = 0; p < kShapes[s].second; ++p) {
      core::ActorMotion a;
      for (int t = 0; t < q.num_frames; ++t) {
        for (int j = 0; j < J; ++j) {
          for (int c = 0; c < 3; ++c) a.joints.push_back(Joint(s, t, p, j, c));
          for (int c = 0; c < 6; ++c) a.rotations_6d.push_back(Rotation(s, t, p, j, c));
        }
        for (int c = 0; c < 3; ++c) a.root.push_back(Root(s, t, p, c));
        a.valid.push_back(Valid(s, t, p));
      }
      for (int j = 0; j < J; ++j)
        for (int c = 0; c < 3; ++c) a.rest_offsets.push_back(Rest(s, p, j, c));
      q.actors.push_back(std::move(a));
    }
    d.sequences.push_back(std::move(q));
  }
  return d;
}

std::string Python() {
  const char* env = std::getenv("DSAG_PYTHON");
  return env && *env ? env : "/usr/bin/python3";
}

std::string Script() {
  if (const char* root = std::getenv("DSAG_SOURCE_DIR"); root && *root)
    return (fs::path(root) / "tests/formats/h5py_check.py").string();
  return (fs::path(__FILE__).parent_path() / "h5py_check.py").string();
}

// Runs the script; returns its exit status and puts its output in `output`.
int RunScript(const std::string& mode, const std::string& file, std::string* output) {
  const std::string log = file + ".log";
  const std::string command =
      "'" + Python() + "' '" + Script() + "' " + mode + " '" + file + "' > '" + log + "' 2>&1";
  const int status = std::system(command.c_str());
  std::ifstream in(log);
  output->assign((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

class DatasetH5pyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string probe = "'" + Python() + "' -c 'import h5py, numpy' > /dev/null 2>&1";
    if (std::system(probe.c_str()) != 0) GTEST_SKIP() << Python() << " lacks h5py";
    ASSERT_TRUE(fs::exists(Script())) << Script();
    dir_ = fs::temp_directory_path() / ("dsag_h5py_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  fs::path dir_;
};

TEST_F(DatasetH5pyTest, H5pyReadsWhatWeWriteWithDocumentedTypesAndValues) {
  const std::string path = (dir_ / "ours.h5").string();
  WriteDataset(path, FormulaDataset());
  std::string output;
  EXPECT_EQ(RunScript("check", path, &output), 0) << output;
  EXPECT_NE(output.find("ok: 4 sequences, 27 frames, 2 actor slots, 24 joints"), std::string::npos)
      << output;
}

TEST_F(DatasetH5pyTest, WeReadWhatH5pyWrites) {
  const std::string path = (dir_ / "theirs.h5").string();
  std::string output;
  ASSERT_EQ(RunScript("write", path, &output), 0) << output;
  const ValidationReport report = ValidateDataset(path);
  EXPECT_TRUE(report.ok) << report.Summary();

  const core::Dataset want = FormulaDataset();
  const core::Dataset got = ReadDataset(path);
  EXPECT_EQ(got.skeleton.Id(), "smpl24");
  EXPECT_EQ(got.class_names, want.class_names);
  EXPECT_EQ(got.class_source_ids, want.class_source_ids);
  EXPECT_EQ(got.provenance.config_yaml, want.provenance.config_yaml);
  EXPECT_EQ(got.provenance.command_line, want.provenance.command_line);
  ASSERT_EQ(got.rejects.size(), 1u);
  EXPECT_EQ(got.rejects[0].detail, want.rejects[0].detail);
  ASSERT_EQ(got.sequences.size(), want.sequences.size());
  for (size_t s = 0; s < want.sequences.size(); ++s) {
    const core::Sequence& a = want.sequences[s];
    const core::Sequence& b = got.sequences[s];
    SCOPED_TRACE(a.name);
    EXPECT_EQ(b.name, a.name);
    EXPECT_EQ(b.label, a.label);
    EXPECT_EQ(b.fps, a.fps);
    EXPECT_EQ(b.camera, a.camera);
    EXPECT_EQ(b.replication, a.replication);
    EXPECT_EQ(b.splits, a.splits);
    EXPECT_EQ(b.columns, a.columns);
    ASSERT_EQ(b.actors.size(), a.actors.size());
    for (size_t p = 0; p < a.actors.size(); ++p) {
      EXPECT_EQ(b.actors[p].joints, a.actors[p].joints);
      EXPECT_EQ(b.actors[p].root, a.actors[p].root);
      EXPECT_EQ(b.actors[p].rotations_6d, a.actors[p].rotations_6d);
      EXPECT_EQ(b.actors[p].valid, a.actors[p].valid);
      EXPECT_EQ(b.actors[p].rest_offsets, a.actors[p].rest_offsets);
    }
  }
  // A spot value, straight from the formula.
  EXPECT_EQ(DatasetReader(path).ReadSequence(3).actors[1].joints[(4 * 24 + 7) * 3 + 1],
            Joint(3, 4, 1, 7, 1));
}

}  // namespace
}  // namespace dsag::formats
