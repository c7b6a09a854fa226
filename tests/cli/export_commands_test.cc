// dsag export as a user runs it, read back by NumPy (Debian's python3-numpy).
#include <gtest/gtest.h>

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

class ExportCommandsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    core::Dataset d = TinyDataset(2, 10);  // 6 sequences, class 2 with two actors
    for (auto& q : d.sequences) q.splits = {{"cross_subject", q.splits.at("xsub")}};
    data_ = dir_.File("tiny.h5");
    formats::WriteDataset(data_, d);
    dataset_ = d;
  }
  TempDir dir_;
  std::string data_;
  core::Dataset dataset_;
};

TEST_F(ExportCommandsTest, NpzHoldsTheDatasetAndNumpyLoadsIt) {
  const std::string out = dir_.File("all.npz");
  const auto r = RunDsag({"export", "--in", data_, "--to", "npz", "--out", out, "--json", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["sequences"], 6);
  const auto z = formats::ReadNpz(out);
  ASSERT_EQ(z.at("joints").shape, (std::vector<int64_t>{6, 11, 2, 52, 3}));
  // Sequence 5 (class 2, k = 1: 11 frames, two actors), actor 2, frame 7, joint 16.
  const auto& q = dataset_.sequences[5];
  const std::vector<float> joints = z.at("joints").ToFloat();
  const int64_t at = (((5 * 11 + 7) * 2 + 1) * 52 + 16) * 3;
  for (int c = 0; c < 3; ++c)
    EXPECT_EQ(joints[at + c], q.actors[1].joints[(7 * 52 + 16) * 3 + c]);
  // Padding past a length is zero and not valid.
  EXPECT_EQ(z.at("lengths").ToInt64()[0], 10);
  EXPECT_EQ(joints[(((0 * 11 + 10) * 2 + 0) * 52 + 0) * 3], 0.0f);
  EXPECT_EQ(z.at("valid").ToInt64()[(0 * 11 + 10) * 2], 0);
  // The real producer's reader.
  std::string py;
  const int rc = RunShell(
      "'" DSAG_PYTHON "' -c \"import numpy as np; z = np.load('" + out +
          "'); assert z['joints'].dtype == np.float32 and z['joints'].shape == (6, 11, 2, 52, 3); "
          "assert list(z['class_names']) == ['wave left arm', 'bend right knee', 'shake hands']; "
          "assert list(z['labels']) == [0, 0, 1, 1, 2, 2] and z['split_cross_subject'].tolist() == "
          "[0, 1, 0, 1, 0, 1]; assert str(z['topology']) == 'smplh52' and z['joint_parents'][1] == 0; "
          "assert z['valid'][4, :, 1].sum() == 10 and z['valid'][0, :, 1].sum() == 0; "
          "print('ok', z['names'][0])\"",
      &py);
  EXPECT_EQ(rc, 0) << py;
  EXPECT_NE(py.find("ok S001C001P001R001A001"), std::string::npos) << py;

  // A split part, and names.
  const auto test = RunDsag({"export", "--in", data_, "--to", "npz", "--out", dir_.File("t.npz"),
                             "--split", "xsub:test", "--json", "-q"});
  ASSERT_EQ(test.exit_code, 0) << test.err;
  EXPECT_EQ(nlohmann::json::parse(test.out)["sequences"], 3);
  const auto named = RunDsag({"export", "--in", data_, "--to", "npz", "--out", dir_.File("n.npz"),
                              "--names", q.name + ",nope", "-q"});
  EXPECT_EQ(named.exit_code, 1);
  EXPECT_NE(named.err.find("no sequence named nope"), std::string::npos) << named.err;
  EXPECT_FALSE(fs::exists(dir_.File("n.npz")));
}

TEST_F(ExportCommandsTest, HumanMl3dWritesTwentyTwoBodyJointsPerActorAndAnIndex) {
  const std::string out = dir_.File("hml");
  const auto r = RunDsag({"export", "--in", data_, "--to", "humanml3d", "--out", out, "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // 6 sequences, 2 of them with two actors: 8 arrays and the index.
  int npy = 0;
  for (const auto& e : fs::directory_iterator(out)) npy += e.path().extension() == ".npy";
  EXPECT_EQ(npy, 8);
  const auto& q = dataset_.sequences[4];
  const auto a = formats::ReadNpy(out + "/" + q.name + "_actor2.npy");
  ASSERT_EQ(a.shape, (std::vector<int64_t>{q.num_frames, 22, 3}));
  EXPECT_EQ(a.ToFloat()[(3 * 22 + 21) * 3 + 1], q.actors[1].joints[(3 * 52 + 21) * 3 + 1]);
  std::ifstream index(out + "/index.csv");
  std::string header, first;
  std::getline(index, header);
  std::getline(index, first);
  EXPECT_EQ(header, "file,name,actor,label,class_name,source_id,frames,fps");
  EXPECT_EQ(first.rfind(dataset_.sequences[0].name + ".npy," + dataset_.sequences[0].name + ",1,0,wave left arm,1,10,", 0), 0u) << first;
  // Not into a folder that holds something.
  const auto again = RunDsag({"export", "--in", data_, "--to", "humanml3d", "--out", out, "-q"});
  EXPECT_EQ(again.exit_code, 1);
}

}  // namespace
}  // namespace dsag::testing
