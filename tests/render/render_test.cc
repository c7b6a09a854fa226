#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/sequence.h"
#include "core/skeleton.h"
#include "render/chart.h"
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
  // and maps 1 m to 0.5 * 0.85 * 480 / 1.1 = 185.45 px.
  const auto q = StaticSequence(s, {-1, 0, 0, 1, 0, 0}, 1);
  SequenceRenderer r(s, q, Plain(), "");
  cv::Mat img;
  r.RenderFrame(0, &img);
  ASSERT_EQ(img.cols, 640);
  ASSERT_EQ(img.rows, 480);
  // The bone (left chain: BGR 200,110,30) passes through x = 320 + 0.5 * 185.45.
  EXPECT_EQ(At(img, 413, 240), cv::Vec3b(200, 110, 30));
  EXPECT_EQ(At(img, 320, 240), cv::Vec3b(200, 110, 30));
  // Well above the bone: background.
  EXPECT_EQ(At(img, 413, 200), cv::Vec3b(250, 250, 250));
  // The projection itself agrees.
  const auto p = r.camera().Project({0.5, 0, 0});
  EXPECT_NEAR(p.x(), 320 + 0.5 * 0.5 * 0.85 * 480 / 1.1, 1e-9);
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

TEST(ChartTest, BarHeightsFollowValues) {
  ChartOptions o;
  o.title = "per-class FID";
  const cv::Mat img = BarChart({"a", "b", "c"}, {1.0, 0.0, 4.0}, o);
  ASSERT_EQ(img.cols, 800);
  // The plot spans x in [70, 780); bar i is centred at 70 + (i + 0.5) * 710 / 3.
  auto column_bar_pixels = [&](int i) {
    const int x = 70 + static_cast<int>((i + 0.5) * 710 / 3);
    int n = 0;
    for (int y = 0; y < img.rows; ++y) n += At(img, x, y) == cv::Vec3b(180, 119, 31);
    return n;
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
  int blue = 0, orange = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      blue += At(img, x, y) == cv::Vec3b(180, 119, 31);
      orange += At(img, x, y) == cv::Vec3b(14, 127, 255);
    }
  EXPECT_GT(blue, 100);
  EXPECT_GT(orange, 100);
  EXPECT_THROW(LineChart({Series{"bad", {0, 1}, {1}}}, o), core::UsageError);
}

}  // namespace
}  // namespace dsag::render
