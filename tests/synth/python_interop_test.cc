// The proof that the layouts are real: `dsag synth` writes small corpora and
// Debian's python3 loads every file with np.load, joblib.load and h5py
// (tests/synth/synth_interop.py), checking keys, shapes, dtypes and, for a
// corpus without corruption, the values against truth.h5.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "tests/cli/run_dsag.h"

namespace dsag::testing {
namespace {

std::string SourceDir() {
  const char* root = std::getenv("DSAG_SOURCE_DIR");
  return root != nullptr ? root : ".";
}

// Runs the interop script; returns its exit code and puts stdout+stderr in *out.
int RunPython(const std::string& corpus, const std::string& format, bool exact, std::string* out) {
  return RunShell(std::string(DSAG_PYTHON) + " " + SourceDir() + "/tests/synth/synth_interop.py '" +
                      corpus + "' " + format + " " + (exact ? "1" : "0"),
                  out);
}

// Short sequences keep the test fast; `clean` turns every kind of
// corruption off, so exact values can be compared.
std::string WriteConfig(const TempDir& dir, bool clean, const std::string& extra) {
  const std::string path = dir.File("synth.yaml");
  std::ofstream out(path);
  out << "corpus:\n  min_frames: 40\n  max_frames: 70\n" << extra;
  if (clean)
    out << "corruption:\n"
           "  body_rotation_sigma_deg: 0\n  finger_rotation_sigma_deg: 0\n"
           "  finger_twist_probability: 0\n  root_sigma_m: 0\n"
           "  root_depth_sigma_m: 0\n  outlier_rate: 0\n  gap_probability: 0\n"
           "  spurious_probability: 0\n  hand_swap_probability: 0\n"
           "  shuffle_detections: false\n";
  return path;
}

struct Case {
  const char* format;
  bool exact;
  std::vector<std::string> flags;
  std::string extra_config;   // Added to the test's config.
  const char* expected_head;  // First two bytes of the VIBE files, hex.
};

TEST(SynthPythonInteropTest, NumpyJoblibAndH5pyLoadWhatSynthWrites) {
  const std::vector<Case> cases = {
      {"expose", true, {}, "", ""},
      {"expose", false, {"--seed", "4"}, "", ""},
      // VIBE's own bytes: protocol 3, no alignment, uncompressed.
      {"vibe", true, {}, "vibe:\n  compress: none\n", "8003"},
      // joblib >= 1.2, zlib-compressed (the default compression).
      {"vibe", false, {"--joblib-variant", "new", "--seed", "4"}, "", "78"},
  };
  for (const Case& c : cases) {
    TempDir dir;
    const std::string corpus = dir.File("corpus");
    std::vector<std::string> args = {"synth",    "--out",
                                     corpus,     "--format",
                                     c.format,   "--classes",
                                     "5",        "--per-class",
                                     "1",        "--threads",
                                     "2",        "-q",  "--json",
                                     "--config", WriteConfig(dir, c.exact, c.extra_config)};
    args.insert(args.end(), c.flags.begin(), c.flags.end());
    const CommandResult r = RunDsag(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("\"sequences\": 5"), std::string::npos) << r.out;
    std::string out;
    EXPECT_EQ(RunPython(corpus, c.format, c.exact, &out), 0) << c.format << ": " << out;
    EXPECT_NE(out.find("ok " + std::string(c.format)), std::string::npos) << out;
    if (*c.expected_head) {
      EXPECT_NE(out.find(std::string("'") + c.expected_head), std::string::npos) << out;
    }
    // truth.h5 passes the project's own validator.
    const CommandResult v = RunDsag({"validate", corpus + "/truth.h5"});
    EXPECT_EQ(v.exit_code, 0) << v.out << v.err;
  }
}

TEST(SynthPythonInteropTest, RefusesANonEmptyOutputFolderWithoutForce) {
  TempDir dir;
  std::ofstream(dir.File("x.txt")) << "x";
  const CommandResult r = RunDsag(
      {"synth", "--out", dir.path(), "--format", "vibe", "--classes", "1", "--per-class", "1"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
  const CommandResult bad = RunDsag({"synth", "--out", dir.File("o"), "--format", "openpose"});
  EXPECT_EQ(bad.exit_code, 1);
}

}  // namespace
}  // namespace dsag::testing
