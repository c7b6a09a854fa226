#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/sequence.h"
#include "core/skeleton.h"
#include <gif_lib.h>

#include <Eigen/Core>

#include "core/rest_template.h"
#include "render/chart.h"
#include "render/gif_writer.h"
#include "render/renderer.h"

namespace dsag::render {
namespace {

// A two-joint skeleton: a root and one left-side child.
core::Skeleton TwoJoints() {
  core::Skeleton s;
  s.topology = core::Topology::kSmpl24;
  s.names = {"pelvis", "left_hip"};
  s.parents = {-1, 0};
  s.body_joints = {0, 1};
  return s;
}

core::Sequence StaticSequence(const core::Skeleton& s, const std::vector<float>& joints_one_frame,
                              int frames, int actors = 1) {
  core::Sequence q;
  q.name = "S001C001P001R001A001";
  q.num_frames = frames;
  for (int p = 0; p < actors; ++p) {
    core::ActorMotion a;
    for (int t = 0; t < frames; ++t)
      for (float v : joints_one_frame) a.joints.push_back(v + 0.01f * t);
    a.valid.assign(frames, 1);
    q.actors.push_back(a);
  }
  return q;
}

RenderOptions Plain() {
  RenderOptions o;
  o.grid = o.trajectory = o.finger_insets = o.joints = o.frame_counter = false;
  o.antialias = false;
  o.bone_thickness = 3;
  o.camera.projection = Projection::kOrthographic;
  o.camera.yaw_deg = 0;
  o.camera.pitch_deg = 0;
  return o;
}

cv::Vec3b At(const cv::Mat& m, int x, int y) { return m.at<cv::Vec3b>(y, x); }

TEST(RenderTest, BoneIsDrawnWhereTheOrthographicProjectionPutsIt) {
  const auto s = TwoJoints();
  // One frame, root at x=-1 and child at x=+1: the fitted camera centres on 0
  // and the 2 m wide box fills 88% of the 640 px width: 1 m = 0.44 * 640 = 281.6 px
  // (the height, 0.4 m at least, would allow more).
  const auto q = StaticSequence(s, {-1, 0, 0, 1, 0, 0}, 1);
  SequenceRenderer r(s, q, Plain(), "");
  cv::Mat img;
  r.RenderFrame(0, &img);
  ASSERT_EQ(img.cols, 640);
  ASSERT_EQ(img.rows, 480);
  // The bone (left chain: BGR 200,110,30) passes through x = 320 + 0.5 * 281.6.
  EXPECT_EQ(At(img, 461, 240), cv::Vec3b(200, 110, 30));
  EXPECT_EQ(At(img, 320, 240), cv::Vec3b(200, 110, 30));
  // Well above the bone: background.
  EXPECT_EQ(At(img, 461, 200), cv::Vec3b(250, 250, 250));
  // The projection itself agrees.
  const auto p = r.camera().Project({0.5, 0, 0});
  EXPECT_NEAR(p.x(), 320 + 0.5 * 0.44 * 640, 1e-9);
  EXPECT_NEAR(p.y(), 240, 1e-9);
}

TEST(RenderTest, UpAxisAndYawRotateTheView) {
  const auto s = TwoJoints();
  const auto q = StaticSequence(s, {0, -1, 0, 0, 1, 0}, 1);
  auto o = Plain();
  SequenceRenderer r(s, q, o, "");
  // y-up: the child (y = +1) appears above the root.
  EXPECT_LT(r.camera().Project({0, 1, 0}).y(), r.camera().Project({0, -1, 0}).y());
  o.camera.up = "-y";
  SequenceRenderer flipped(s, q, o, "");
  EXPECT_GT(flipped.camera().Project({0, 1, 0}).y(), flipped.camera().Project({0, -1, 0}).y());
  // Yaw 90 degrees: world +z (the figure's front) moves to the image's side.
  o = Plain();
  o.camera.yaw_deg = 90;
  SequenceRenderer side(s, q, o, "");
  EXPECT_GT(std::abs(side.camera().Project({0, 0, 1}).x() - 320), 100);
  EXPECT_NEAR(side.camera().Project({1, 0, 0}).x(), 320, 1e-6);
  // Positive pitch looks down from above: on the ground, a point nearer the
  // camera (+z, the figure's front) appears lower in the image than one behind.
  o = Plain();
  o.camera.pitch_deg = 30;
  SequenceRenderer above(s, q, o, "");
  EXPECT_GT(above.camera().Project({0, -1, 1}).y(), above.camera().Project({0, -1, -1}).y());
}

TEST(RenderTest, SameInputGivesSameBytes) {
  const auto s = core::MakeSkeleton(core::Topology::kSmplh52);
  std::vector<float> pose;
  for (int j = 0; j < s.num_joints(); ++j) {
    pose.push_back(0.02f * j * (j % 2 ? 1 : -1));
    pose.push_back(1.0f - 0.03f * j);
    pose.push_back(0.01f * (j % 5));
  }
  const auto q = StaticSequence(s, pose, 5, 2);
  RenderOptions o;  // Everything on: grid, trajectory, insets, antialiasing.
  SequenceRenderer a(s, q, o, "two actors"), b(s, q, o, "two actors");
  cv::Mat x, y;
  a.RenderFrame(3, &x);
  b.RenderFrame(3, &y);
  ASSERT_EQ(x.size(), y.size());
  EXPECT_EQ(cv::norm(x, y, cv::NORM_INF), 0.0);
  std::vector<uchar> px, py;
  cv::imencode(".png", x, px);
  cv::imencode(".png", y, py);
  EXPECT_EQ(px, py);
  // Something other than background was drawn, and the insets are white boxes.
  EXPECT_GT(cv::norm(x - cv::Scalar(250, 250, 250), cv::NORM_L1), 1e5);
  EXPECT_EQ(At(x, 12, 480 - 12 - 20), cv::Vec3b(255, 255, 255));
}

TEST(RenderTest, InvalidFramesAreNotDrawn) {
  const auto s = TwoJoints();
  auto q = StaticSequence(s, {-1, 0, 0, 1, 0, 0}, 2);
  q.actors[0].valid[1] = 0;
  SequenceRenderer r(s, q, Plain(), "");
  cv::Mat img;
  r.RenderFrame(1, &img);
  EXPECT_EQ(cv::norm(img - cv::Scalar(250, 250, 250), cv::NORM_L1), 0.0);
  EXPECT_THROW(r.RenderFrame(2, &img), core::UsageError);
}

TEST(RenderTest, ContactSheetTilesEvenlySpacedFrames) {
  const auto s = TwoJoints();
  const auto q = StaticSequence(s, {-1, 0, 0, 1, 0, 0}, 30);
  SequenceRenderer r(s, q, Plain(), "");
  const cv::Mat sheet = r.ContactSheet(8, 4, 160);
  EXPECT_EQ(sheet.cols, 640);
  EXPECT_EQ(sheet.rows, 2 * 120);
}

TEST(RenderTest, Mp4ReopensWithTheRightFrameCountAndSize) {
  const auto s = TwoJoints();
  const auto q = StaticSequence(s, {-1, 0, 0, 1, 0, 0}, 12);
  SequenceRenderer a(s, q, RenderOptions{}, "a"), b(s, q, RenderOptions{}, "b");
  const auto dir = std::filesystem::temp_directory_path() / "dsag-render-test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "clip.mp4").string();
  WriteVideo(path, {&a, &b}, 30);
  cv::VideoCapture cap(path);
  ASSERT_TRUE(cap.isOpened());
  EXPECT_EQ(static_cast<int>(cap.get(cv::CAP_PROP_FRAME_WIDTH)), 1280);
  EXPECT_EQ(static_cast<int>(cap.get(cv::CAP_PROP_FRAME_HEIGHT)), 480);
  int frames = 0;
  cv::Mat f;
  while (cap.read(f)) ++frames;
  EXPECT_EQ(frames, 12);
  // No temp file left beside the output.
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) entries += e.is_regular_file();
  EXPECT_EQ(entries, 1);
  std::filesystem::remove_all(dir);
}

// A standing figure (the rest template) fills the frame's height, in either
// projection, not a third of it.
TEST(RenderTest, TheMotionsBoxFillsTheFrame) {
  const auto s = core::MakeSkeleton(core::Topology::kSmplh52);
  const auto offsets = core::RestOffsets(s);
  std::vector<float> joints(s.num_joints() * 3);
  std::vector<Eigen::Vector3d> pos(s.num_joints());
  for (int j = 0; j < s.num_joints(); ++j) {
    Eigen::Vector3d o(offsets[3 * j], offsets[3 * j + 1], offsets[3 * j + 2]);
    pos[j] = (j == 0 ? Eigen::Vector3d(0, 0.95, 0) : pos[s.parents[j]]) + o;
    for (int k = 0; k < 3; ++k) joints[3 * j + k] = static_cast<float>(pos[j][k]);
  }
  const auto q = StaticSequence(s, joints, 1);
  for (const auto projection : {Projection::kOrthographic, Projection::kPerspective}) {
    auto o = Plain();
    o.camera.projection = projection;
    o.camera.pitch_deg = 15;
    o.camera.yaw_deg = 30;
    SequenceRenderer r(s, q, o, "");
    double top = 1e9, bottom = -1e9;
    for (const auto& x : pos) {
      const auto px = r.camera().Project(x);
      top = std::min(top, px.y());
      bottom = std::max(bottom, px.y());
      EXPECT_GT(px.x(), 0);
      EXPECT_LT(px.x(), 640);
    }
    EXPECT_GT(bottom - top, 0.75 * 480) << static_cast<int>(projection);
    EXPECT_GE(top, 0);
    EXPECT_LE(bottom, 480);
  }
}

// Two actors: the second in its own colours (not a grey tint), with a legend.
TEST(RenderTest, SecondActorHasItsOwnColoursAndALegend) {
  const auto s = TwoJoints();
  core::Sequence q = StaticSequence(s, {-1, 0, 0, -0.2f, 0, 0}, 1, 2);
  for (size_t k = 0; k < q.actors[1].joints.size(); k += 3) q.actors[1].joints[k] += 1.2f;
  SequenceRenderer r(s, q, Plain(), "");
  cv::Mat img;
  r.RenderFrame(0, &img);
  int teal = 0, legend = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      if (At(img, x, y) == cv::Vec3b(150, 140, 0)) (y < 60 ? legend : teal)++;
  EXPECT_GT(teal, 50);    // actor 2's left chain
  EXPECT_GT(legend, 10);  // its swatch in the legend
}

// The SVG sheet holds the same tiles as the raster one, as vector elements.
TEST(RenderTest, SvgSheetHasOneClippedGroupPerTile) {
  const auto s = TwoJoints();
  const auto q = StaticSequence(s, {-1, 0, 0, 1, 0, 0}, 30);
  auto o = Plain();
  o.width = 200, o.height = 100;
  SequenceRenderer r(s, q, o, "title <&>");
  const std::string svg = SvgSheet({&r, &r}, 4, 2);
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("width=\"800\" height=\"200\""), std::string::npos) << svg.substr(0, 200);
  size_t groups = 0;
  for (size_t at = 0; (at = svg.find("<g transform", at)) != std::string::npos; ++at) ++groups;
  EXPECT_EQ(groups, 8u);
  EXPECT_NE(svg.find("stroke=\"#1e6ec8\""), std::string::npos);  // the left chain, BGR 200,110,30
  EXPECT_NE(svg.find("title &lt;&amp;&gt;"), std::string::npos);
  EXPECT_EQ(svg.substr(svg.size() - 7), "</svg>\n");
}

TEST(RenderTest, GifHasEveryFrameAtTheFrameSize) {
  const auto dir = std::filesystem::temp_directory_path() / "dsag-gif-test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "a.gif").string();
  std::vector<cv::Mat> frames;
  for (int t = 0; t < 5; ++t) frames.emplace_back(60, 80, CV_8UC3, cv::Scalar(40 * t, 100, 250 - 40 * t));
  WriteGif(path, frames, 25);
  int error = 0;
  GifFileType* gif = DGifOpenFileName(path.c_str(), &error);
  ASSERT_NE(gif, nullptr);
  ASSERT_EQ(DGifSlurp(gif), GIF_OK);
  EXPECT_EQ(gif->SWidth, 80);
  EXPECT_EQ(gif->SHeight, 60);
  EXPECT_EQ(gif->ImageCount, 5);
  GraphicsControlBlock gcb;
  ASSERT_EQ(DGifSavedExtensionToGCB(gif, 0, &gcb), GIF_OK);
  EXPECT_EQ(gcb.DelayTime, 4);  // 25 fps
  // The last frame's colour survives the palette: BGR (160, 100, 90).
  const GifColorType& c =
      gif->SavedImages[4].ImageDesc.ColorMap->Colors[gif->SavedImages[4].RasterBits[0]];
  EXPECT_NEAR(c.Red, 90, 8);
  EXPECT_NEAR(c.Green, 100, 8);
  EXPECT_NEAR(c.Blue, 160, 8);
  DGifCloseFile(gif, &error);
  EXPECT_THROW(WriteGif(path, {}, 25), core::InputError);
  std::filesystem::remove_all(dir);
}

TEST(RenderTest, WriteImageFailsClearlyOnUnwritableFolder) {
  cv::Mat img(10, 10, CV_8UC3, cv::Scalar(0, 0, 0));
  EXPECT_THROW(WriteImage("/nonexistent-dir/x.png", img), core::InputError);
}

TEST(ChartTest, NiceTicksUseOneTwoFiveSteps) {
  EXPECT_EQ(NiceTicks(0, 10, 5), (std::vector<double>{0, 2, 4, 6, 8, 10}));
  EXPECT_EQ(NiceTicks(0.13, 0.61, 5), (std::vector<double>{0.2, 0.3, 0.4, 0.5, 0.6}));
  const auto t = NiceTicks(-3, 47, 5);
  EXPECT_EQ(t.front(), 0);
  EXPECT_EQ(t.back(), 40);
}

// Pixels of exactly `bgr` (the palette's first two: blue, orange) in `roi`
// (the whole image by default).
int CountColour(const cv::Mat& img, const cv::Vec3b& bgr, cv::Rect roi = cv::Rect()) {
  if (roi.area() == 0) roi = cv::Rect(0, 0, img.cols, img.rows);
  int n = 0;
  for (int y = roi.y; y < roi.y + roi.height; ++y)
    for (int x = roi.x; x < roi.x + roi.width; ++x) n += At(img, x, y) == bgr;
  return n;
}
const cv::Vec3b kBlue(180, 119, 31), kOrange(14, 127, 255);

TEST(ChartTest, BarHeightsFollowValues) {
  ChartOptions o;
  o.title = "per-class FID";
  const cv::Mat img = BarChart({"a", "b", "c"}, {1.0, 0.0, 4.0}, o);
  ASSERT_EQ(img.cols, 800);
  // The plot spans x in [70, 780); bar i is centred at 70 + (i + 0.5) * 710 / 3.
  auto column_bar_pixels = [&](int i) {
    return CountColour(img, kBlue, cv::Rect(70 + static_cast<int>((i + 0.5) * 710 / 3), 0, 1, img.rows));
  };
  const int a = column_bar_pixels(0), b = column_bar_pixels(1), c = column_bar_pixels(2);
  EXPECT_EQ(b, 0);
  EXPECT_GT(a, 0);
  EXPECT_NEAR(static_cast<double>(c) / a, 4.0, 0.1);
  EXPECT_THROW(BarChart({"a"}, {1, 2}, o), core::UsageError);
}


TEST(ChartTest, LineChartDrawsEverySeries) {
  ChartOptions o;
  o.log_y = true;
  Series loss{"loss", {0, 1, 2, 3}, {10, 5, 2, 1}}, kl{"kl", {0, 1, 2, 3}, {0.5, 0.4, 0.3, 0.2}};
  const cv::Mat img = LineChart({loss, kl}, o);
  EXPECT_GT(CountColour(img, kBlue), 100);
  EXPECT_GT(CountColour(img, kOrange), 100);
  EXPECT_THROW(LineChart({Series{"bad", {0, 1}, {1}}}, o), core::UsageError);
}

TEST(ChartTest, ASeriesWithNothingToDrawHasNoColourSample) {
  ChartOptions o;
  o.log_y = true;
  const double nan = std::nan("");
  Series loss{"loss", {0, 1, 2}, {10, 5, 2}}, leg{"leg", {0, 1, 2}, {0, nan, -1}};
  const cv::Mat img = LineChart({loss, leg}, o);
  EXPECT_GT(CountColour(img, kBlue), 100);
  EXPECT_EQ(CountColour(img, kOrange), 0);  // neither a line nor a legend sample in the second colour
  // With one drawable point the sample is back.
  leg.y = {0, 1, -1};
  EXPECT_GT(CountColour(LineChart({loss, leg}, o), kOrange), 10);
}

TEST(ChartTest, LinesUnderTheLegendAreFaded) {
  // A flat line at the top of the plot runs through the legend's rows: in
  // the legend's right part (names, no colour samples) none of its pixels
  // keep their colour; left of the legend they do.
  ChartOptions o;
  Series top{"top", {0, 10}, {1, 1}}, low{"a longer name", {0, 10}, {0, 0}};
  const cv::Mat img = LineChart({top, low}, o);
  const int right = 70 + (o.width - 90);  // the plot spans x in [70, right)
  EXPECT_EQ(CountColour(img, kBlue, cv::Rect(right - 30, 40, 26, 60)), 0);
  EXPECT_GT(CountColour(img, kBlue, cv::Rect(80, 40, 120, 60)), 100);
}

}  // namespace
}  // namespace dsag::render
