// dsag import as a user runs it, its outputs read back by h5py (Debian's
// python3-h5py) and checked by dsag validate.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "formats/dataset.h"
#include "tests/cli/run_dsag.h"

namespace dsag::testing {
namespace {

namespace fs = std::filesystem;

TEST(ImportCommand, NtuKinectFolderToAValidDatasetH5pyReads) {
  TempDir dir;
  const std::string out = dir.File("ntu.h5");
  const auto r = RunDsag({"import", "--source", "ntu-kinect", "--in", FixturePath("import/ntu"),
                          "--out", out, "--json", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["sequences"], 2);
  EXPECT_EQ(j["inputs"], 3);
  EXPECT_EQ(j["rejects_by_reason"]["no_frames"], 1);
  EXPECT_EQ(j["skeleton"], "ntu25");
  EXPECT_EQ(RunDsag({"validate", out}).exit_code, 0);
  std::string py;
  const int rc = RunShell(
      "'" DSAG_PYTHON "' -c \"import h5py; f = h5py.File('" + out +
          "', 'r'); assert f.attrs['source'] == 'ntu-kinect'; "
          "assert list(f['sequences/name'].asstr()[()]) == ['S001C002P003R001A050', 'S017C001P008R002A001']; "
          "assert f['sequences/num_actors'][()].tolist() == [2, 1]; "
          "assert f['sequences/split_cross_view'][()].tolist() == [0, 1]; "
          "assert f['rejects/reason'].asstr()[0] == 'no_frames'; "
          "assert 'rotations_6d' not in f['frames']; print('ok')\"",
      &py);
  EXPECT_EQ(rc, 0) << py;

  // The text summary without --json.
  const auto text = RunDsag({"import", "--source", "ntu-kinect", "--in", FixturePath("import/ntu"),
                             "--out", dir.File("b.h5"), "-q"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("2 sequences, 1 rejects"), std::string::npos) << text.out;
}

TEST(ImportCommand, AmassWithABodyModelAndHumanAct12) {
  TempDir dir;
  const auto a = RunDsag({"import", "--source", "amass", "--in", FixturePath("import/amass"), "--out",
                          dir.File("a.h5"), "--body-model", FixturePath("body_model/tiny_smplx.npz"),
                          "--fps", "30", "--json", "-q"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto ja = nlohmann::json::parse(a.out);
  EXPECT_EQ(ja["frames"], 3 + 4);
  EXPECT_NE(ja["rest_offsets"].get<std::string>().find("tiny_smplx.npz"), std::string::npos);
  EXPECT_EQ(RunDsag({"validate", dir.File("a.h5")}).exit_code, 0);
  const formats::DatasetReader reader(dir.File("a.h5"));
  EXPECT_TRUE(reader.has_rotations());
  EXPECT_NE(reader.provenance().config_yaml.find("fps: 30"), std::string::npos);

  const auto h = RunDsag({"import", "--source", "humanact12", "--in",
                          FixturePath("import/humanact12poses.pkl"), "--out", dir.File("h.h5"),
                          "--json", "-q"});
  ASSERT_EQ(h.exit_code, 0) << h.err;
  EXPECT_EQ(nlohmann::json::parse(h.out)["up"], "-y");
  EXPECT_EQ(nlohmann::json::parse(h.out)["classes"], 12);
  // What the rest of dsag does with it: export to NumPy.
  const auto e = RunDsag({"export", "--in", dir.File("h.h5"), "--to", "npz", "--out",
                          dir.File("h.npz"), "-q"});
  EXPECT_EQ(e.exit_code, 0) << e.err;
}

TEST(ImportCommand, UsageMistakesAreNamed) {
  TempDir dir;
  auto err = [&](const std::vector<std::string>& args) {
    const auto r = RunDsag(args);
    EXPECT_EQ(r.exit_code, 1) << r.err;
    return r.err;
  };
  EXPECT_NE(err({"import", "--source", "kit-ml", "--in", FixturePath("import/ntu"), "--out", dir.File("x.h5")})
                .find("--source"),
            std::string::npos);
  EXPECT_NE(err({"import", "--source", "h36m", "--in", FixturePath("import/ntu"), "--out", dir.File("x.h5")})
                .find("import/ntu"),
            std::string::npos);
  EXPECT_NE(err({"import", "--source", "amass", "--in", FixturePath("import/ntu"), "--out", dir.File("x.h5"),
                 "--config", FixturePath("import/amass_expected.npz")})
                .find("--config (a class table) is for --source ntu-kinect"),
            std::string::npos);
  EXPECT_NE(err({"import", "--source", "ntu-kinect", "--in", FixturePath("import/ntu"), "--out",
                 dir.File("x.h5"), "--up", "z"})
                .find("fixed for --source ntu-kinect"),
            std::string::npos);
  // humanact12 wants the pickle, not a folder.
  EXPECT_NE(err({"import", "--source", "humanact12", "--in", FixturePath("import/ntu"), "--out",
                 dir.File("x.h5")})
                .find("import/ntu"),
            std::string::npos);
  // A failed run shows its error, not a last progress line before it.
  fs::create_directories(dir.File("empty"));
  const std::string empty = err({"import", "--source", "amass", "--in", dir.File("empty"), "--out",
                                 dir.File("x.h5")});
  EXPECT_NE(empty.find("no .npz file under"), std::string::npos) << empty;
  EXPECT_EQ(empty.find("import 0"), std::string::npos) << empty;
  // Writing over the input is refused before anything is read.
  const std::string copy = dir.File("in.pkl");
  fs::copy_file(FixturePath("import/humanact12poses.pkl"), copy);
  EXPECT_NE(err({"import", "--source", "humanact12", "--in", copy, "--out", copy}).find("--out"),
            std::string::npos);
  EXPECT_EQ(fs::file_size(copy), fs::file_size(FixturePath("import/humanact12poses.pkl")));
  EXPECT_FALSE(fs::exists(dir.File("x.h5")));
}

}  // namespace
}  // namespace dsag::testing
