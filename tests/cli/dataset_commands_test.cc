// validate, inspect and render on files written by our writer.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "formats/dataset.h"
#include "formats/npy.h"
#include "tests/cli/run_dsag.h"
#include "tests/cli/tiny_dataset.h"

namespace dsag::testing {
namespace {

class DatasetCommandsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = dir_.File("tiny.h5");
    formats::WriteDataset(path_, TinyDataset());
  }
  TempDir dir_;
  std::string path_;
};

TEST_F(DatasetCommandsTest, ValidateAcceptsASoundFile) {
  const auto r = RunDsag({"validate", path_});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("ok"), std::string::npos) << r.out;
}

TEST_F(DatasetCommandsTest, ValidateRejectsATruncatedFileWithAReason) {
  const auto size = std::filesystem::file_size(path_);
  std::filesystem::resize_file(path_, size / 2);
  const auto r = RunDsag({"validate", "--json", path_});
  EXPECT_EQ(r.exit_code, 1);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["ok"].get<bool>());
  ASSERT_FALSE(j["files"][path_]["problems"].empty());
}

TEST_F(DatasetCommandsTest, ValidateOfSeveralFilesPrintsOneJsonDocument) {
  const std::string copy = dir_.File("copy.h5");
  std::filesystem::copy_file(path_, copy);
  std::filesystem::resize_file(copy, std::filesystem::file_size(copy) / 2);
  const auto r = RunDsag({"validate", "--json", path_, copy});
  EXPECT_EQ(r.exit_code, 1);
  const auto j = nlohmann::json::parse(r.out);  // One document: no "extra data".
  EXPECT_FALSE(j["ok"].get<bool>());
  EXPECT_TRUE(j["files"][path_]["ok"].get<bool>());
  EXPECT_FALSE(j["files"][copy]["ok"].get<bool>());
}

TEST_F(DatasetCommandsTest, ValidateReportsAMissingFile) {
  const auto r = RunDsag({"validate", dir_.File("nope.h5")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("nope.h5"), std::string::npos) << r.err;
}

TEST_F(DatasetCommandsTest, InspectCountsClassesSplitsAndRejects) {
  const auto r = RunDsag({"inspect", "--json", path_});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["num_sequences"], 6);
  EXPECT_EQ(j["skeleton"], "smplh52");
  EXPECT_EQ(j["max_actors"], 2);
  EXPECT_EQ(j["total_frames"], 3 * (24 + 25));
  EXPECT_EQ(j["lengths"]["min"], 24);
  EXPECT_EQ(j["lengths"]["max"], 25);
  EXPECT_EQ(j["actors"]["1"], 4);
  EXPECT_EQ(j["actors"]["2"], 2);
  ASSERT_EQ(j["classes"].size(), 3u);
  EXPECT_EQ(j["classes"][2]["name"], "shake hands");
  EXPECT_EQ(j["classes"][2]["source_id"], 58);
  EXPECT_EQ(j["classes"][0]["sequences"], 2);
  EXPECT_EQ(j["classes"][0]["splits"]["xsub"]["train"], 1);
  EXPECT_EQ(j["classes"][0]["splits"]["xsub"]["test"], 1);
  EXPECT_EQ(j["rejects"]["total"], 1);
  EXPECT_EQ(j["rejects"]["by_reason"]["too_short"], 1);
  EXPECT_EQ(j["empty_classes"], 0);
  int64_t train = 0, test = 0;
  for (const auto& k : j["classes"]) {
    train += k["splits"]["xsub"]["train"].get<int64_t>();
    test += k["splits"]["xsub"]["test"].get<int64_t>();
  }
  EXPECT_EQ(j["split_totals"]["xsub"]["train"], train);
  EXPECT_EQ(j["split_totals"]["xsub"]["test"], test);
  for (const auto& [fps, n] : j["fps"].items())
    EXPECT_EQ(fps.find('.'), std::string::npos) << fps;  // "30", not "30.000000".
  const auto text = RunDsag({"inspect", path_});
  EXPECT_NE(text.out.find("shake hands"), std::string::npos) << text.out;
}

TEST_F(DatasetCommandsTest, InspectListsTheClassesPresentWithFullNames) {
  core::Dataset d = TinyDataset();
  const std::string long_name = "a class name well beyond thirty-two characters, kept whole";
  d.class_names.push_back(long_name);
  d.class_source_ids.push_back(90);
  d.class_names.push_back("never seen");
  d.class_source_ids.push_back(91);
  d.sequences[0].label = 3;
  const std::string path = dir_.File("wide.h5");
  formats::WriteDataset(path, d);
  const auto r = RunDsag({"inspect", "--json", path});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["num_classes"], 5);
  EXPECT_EQ(j["empty_classes"], 1);
  for (const auto& k : j["classes"]) EXPECT_NE(k["name"], "never seen");
  const auto text = RunDsag({"inspect", path});
  EXPECT_NE(text.out.find(long_name), std::string::npos) << text.out;
  EXPECT_EQ(text.out.find("never seen"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("1 of the 5 classes"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find(" total"), std::string::npos) << text.out;
}

TEST_F(DatasetCommandsTest, RenderWritesAContactSheetOfTheRequestedLayout) {
  const std::string png = dir_.File("sheet.png");
  const auto r = RunDsag({"render", "--in", path_, "--name", "S001C001P001R001A058", "--out", png,
                          "--sheet", "6", "--columns", "3"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat img = cv::imread(png);
  EXPECT_EQ(img.cols, 3 * 640);  // tiles at --size (640x480 by default)
  EXPECT_EQ(img.rows, 2 * 480);
  // --size is the tile size: 800x800 in two columns is a 1600 x 1600 sheet of 4.
  const auto big = RunDsag({"render", "--in", path_, "--index", "0", "--out", png, "--sheet", "4",
                            "--columns", "2", "--size", "800x800", "-q"});
  ASSERT_EQ(big.exit_code, 0) << big.err;
  const cv::Mat sheet = cv::imread(png);
  EXPECT_EQ(sheet.cols, 1600);
  EXPECT_EQ(sheet.rows, 1600);
}

// The other outputs: H.264 MP4, an animated GIF, a vector SVG sheet; NumPy
// inputs with the up axis told from the data.
TEST_F(DatasetCommandsTest, RenderWritesGifSvgAndNumpyInputsRightSideUp) {
  const auto mp4 = RunDsag({"render", "--in", path_, "--index", "0", "--out", dir_.File("a.mp4"),
                            "--size", "320x240", "--json", "-q"});
  ASSERT_EQ(mp4.exit_code, 0) << mp4.err;
  const auto m = nlohmann::json::parse(mp4.out);
  EXPECT_TRUE(m["codec"] == "h264" || m["codec"] == "mpeg4") << m;
  const auto gif = RunDsag({"render", "--in", path_, "--index", "0", "--out", dir_.File("a.gif"),
                            "--size", "160x120", "-q"});
  ASSERT_EQ(gif.exit_code, 0) << gif.err;
  std::ifstream g(dir_.File("a.gif"), std::ios::binary);
  char magic[6] = {};
  g.read(magic, 6);
  EXPECT_EQ(std::string(magic, 6), "GIF89a");
  const auto svg = RunDsag({"render", "--in", path_, "--index", "0", "--out", dir_.File("a.svg"),
                            "--sheet", "2", "-q"});
  ASSERT_EQ(svg.exit_code, 0) << svg.err;
  std::ifstream v(dir_.File("a.svg"));
  const std::string text((std::istreambuf_iterator<char>(v)), {});
  EXPECT_NE(text.find("<svg xmlns="), std::string::npos);
  EXPECT_NE(text.find("<line"), std::string::npos);
  const auto bad = RunDsag({"render", "--in", path_, "--out", dir_.File("a.bmp")});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find(".gif"), std::string::npos) << bad.err;

  // A NumPy set with y down (action2motion's habit): drawn with up = -y.
  const formats::DatasetReader reader(path_);
  const core::Sequence q = reader.ReadSequence(0);
  std::vector<float> flipped = q.actors[0].joints;
  for (size_t k = 1; k < flipped.size(); k += 3) flipped[k] = -flipped[k];
  formats::WriteNpy(dir_.File("gen.npy"),
                    formats::NpyArray::FromFloat({1, q.num_frames, 52, 3}, flipped));
  const auto numpy = RunDsag({"render", "--in", dir_.File("gen.npy"), "--out", dir_.File("n.png"),
                              "--sheet", "2", "--json", "-q"});
  ASSERT_EQ(numpy.exit_code, 0) << numpy.err;
  EXPECT_EQ(nlohmann::json::parse(numpy.out)["up"], "-y");
  const auto forced = RunDsag({"render", "--in", dir_.File("gen.npy"), "--out", dir_.File("n.png"),
                               "--sheet", "2", "--up", "y", "--json", "-q"});
  EXPECT_EQ(nlohmann::json::parse(forced.out)["up"], "y");
  // --up auto, the default shown in --help, is what leaving it out does.
  const auto automatic = RunDsag({"render", "--in", dir_.File("gen.npy"), "--out", dir_.File("n.png"),
                                  "--sheet", "2", "--up", "auto", "--json", "-q"});
  ASSERT_EQ(automatic.exit_code, 0) << automatic.err;
  EXPECT_EQ(nlohmann::json::parse(automatic.out)["up"], "-y");
}

TEST_F(DatasetCommandsTest, RenderComparesTwoFilesInOneVideo) {
  const std::string mp4 = dir_.File("cmp.mp4");
  const auto r = RunDsag({"render", "--in", path_, "--index", "1", "--out", mp4, "--compare", path_,
                          "--size", "320x240"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  cv::VideoCapture cap(mp4);
  ASSERT_TRUE(cap.isOpened());
  EXPECT_EQ(static_cast<int>(cap.get(cv::CAP_PROP_FRAME_WIDTH)), 640);
  int frames = 0;
  for (cv::Mat f; cap.read(f);) ++frames;
  EXPECT_EQ(frames, 25);  // Sequence 1 of class 0 has 24 + 1 frames.
}

TEST_F(DatasetCommandsTest, RenderRejectsBadSelections) {
  EXPECT_EQ(
      RunDsag({"render", "--in", path_, "--index", "99", "--out", dir_.File("x.png")}).exit_code,
      1);
  const auto r = RunDsag({"render", "--in", path_, "--name", "S999", "--out", dir_.File("x.png")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no sequence named S999"), std::string::npos) << r.err;
  EXPECT_EQ(
      RunDsag({"render", "--in", path_, "--size", "big", "--out", dir_.File("x.png")}).exit_code,
      1);
}

TEST_F(DatasetCommandsTest, RefineWritesAValidDatasetWithItsSummaryColumns) {
  for (const char* method : {"ceres", "savgol", "one-euro", "none"}) {
    const std::string out = dir_.File(std::string("refined-") + method + ".h5");
    const auto r = RunDsag({"refine", "--in", path_, "--out", out, "--method", method, "--json"});
    ASSERT_EQ(r.exit_code, 0) << method << ": " << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["sequences"], 6) << method;
    EXPECT_EQ(RunDsag({"validate", out}).exit_code, 0) << method;
    const auto d = formats::ReadDataset(out);
    ASSERT_EQ(d.sequences.size(), 6u);
    EXPECT_TRUE(d.sequences[0].columns.count("refine_status")) << method;
  }
}

TEST_F(DatasetCommandsTest, RefineRejectsAnUnknownMethodAndConfigKey) {
  EXPECT_EQ(
      RunDsag({"refine", "--in", path_, "--out", dir_.File("x.h5"), "--method", "magic"}).exit_code,
      1);
  const std::string config = dir_.File("bad.yaml");
  std::ofstream(config) << "solver:\n  max_iteratons: 3\n";
  const auto r = RunDsag({"refine", "--in", path_, "--out", dir_.File("x.h5"), "--config", config});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("max_iteratons"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir_.File("x.h5")));
}

}  // namespace
}  // namespace dsag::testing
