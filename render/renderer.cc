#include "render/renderer.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <random>

#include "core/error.h"
#include "core/file_io.h"

namespace dsag::render {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

// BGR colours. Left chain blue, right chain red, spine green, fingers each
// their own hue so a swapped or twisted finger stands out.
const cv::Scalar kLeft(200, 110, 30), kRight(40, 40, 220), kSpine(60, 150, 60);
const cv::Scalar kThumb(0, 190, 255), kIndex(220, 0, 220), kMiddle(200, 200, 0), kRing(0, 200, 0),
    kPinky(130, 0, 255);
const cv::Scalar kBackground(250, 250, 250), kGridColor(215, 215, 215), kText(40, 40, 40),
    kTrajectory(150, 150, 150);

bool Contains(const std::string& s, const char* what) { return s.find(what) != std::string::npos; }

cv::Scalar ColorFor(const std::string& name) {
  if (Contains(name, "thumb")) return kThumb;
  if (Contains(name, "index")) return kIndex;
  if (Contains(name, "middle")) return kMiddle;
  if (Contains(name, "ring")) return kRing;
  if (Contains(name, "pinky") || Contains(name, "hand_tip")) return kPinky;
  if (Contains(name, "left")) return kLeft;
  if (Contains(name, "right")) return kRight;
  return kSpine;
}

// Actors after the first are drawn in lighter tints of the same palette.
cv::Scalar Tint(const cv::Scalar& c, int actor) {
  if (actor == 0) return c;
  const double a = 0.45;
  return cv::Scalar(c[0] + a * (255 - c[0]), c[1] + a * (255 - c[1]), c[2] + a * (255 - c[2]));
}

cv::Point ToPoint(const Vector2d& p) {
  // Round half away from zero, clamped to a range cv::line handles.
  const double lim = 1e6;
  return cv::Point(static_cast<int>(std::lround(std::clamp(p.x(), -lim, lim))),
                   static_cast<int>(std::lround(std::clamp(p.y(), -lim, lim))));
}

Vector3d JointAt(const core::ActorMotion& a, int t, int j, int J) {
  const float* p = a.joints.data() + (static_cast<size_t>(t) * J + j) * 3;
  return Vector3d(p[0], p[1], p[2]);
}

void DottedRect(cv::Mat* image, const cv::Rect& r, const cv::Scalar& color) {
  const int dash = 4;
  for (int x = r.x; x < r.x + r.width; x += 2 * dash) {
    const int x2 = std::min(x + dash, r.x + r.width);
    cv::line(*image, {x, r.y}, {x2, r.y}, color, 1);
    cv::line(*image, {x, r.y + r.height}, {x2, r.y + r.height}, color, 1);
  }
  for (int y = r.y; y < r.y + r.height; y += 2 * dash) {
    const int y2 = std::min(y + dash, r.y + r.height);
    cv::line(*image, {r.x, y}, {r.x, y2}, color, 1);
    cv::line(*image, {r.x + r.width, y}, {r.x + r.width, y2}, color, 1);
  }
}

// The wrist followed by every joint below it, for one side's hand.
std::vector<int> HandOf(const core::Skeleton& s, int wrist) {
  std::vector<int> out;
  if (wrist < 0) return out;
  out.push_back(wrist);
  for (int j : s.hand_joints) {
    int k = j;
    while (k > 0 && k != wrist) k = s.parents[k];
    if (k == wrist) out.push_back(j);
  }
  return out;
}

}  // namespace

bool RenderOptions::Check(std::string* error) const {
  if (width < 64 || height < 64 || width > 8192 || height > 8192) {
    *error = "image size must lie in [64, 8192] pixels on each side";
    return false;
  }
  if (bone_thickness < 1 || joint_radius < 0) {
    *error = "bone_thickness must be >= 1 and joint_radius >= 0";
    return false;
  }
  return camera.Check(error);
}

SequenceRenderer::SequenceRenderer(const core::Skeleton& skeleton, const core::Sequence& sequence,
                                   const RenderOptions& options, std::string title)
    : skeleton_(skeleton),
      sequence_(sequence),
      options_(options),
      title_(std::move(title)),
      camera_(options.camera, options.width, options.height) {
  std::string error;
  if (!options_.Check(&error)) throw core::UsageError(error);
  const int J = skeleton_.num_joints();
  for (size_t p = 0; p < sequence_.actors.size(); ++p)
    if (sequence_.actors[p].joints.size() != static_cast<size_t>(sequence_.num_frames) * J * 3)
      throw core::InputError(sequence_.name, "actor " + std::to_string(p) + " joints",
                             "expected " + std::to_string(sequence_.num_frames) + " x " +
                                 std::to_string(J) + " x 3 values");
  // Fit the camera to every valid joint of every frame.
  Vector3d lo = Vector3d::Constant(std::numeric_limits<double>::max()), hi = -lo;
  ground_ = std::numeric_limits<double>::max();
  const Vector3d up = camera_.Up();
  bool any = false;
  for (const auto& a : sequence_.actors)
    for (int t = 0; t < sequence_.num_frames; ++t) {
      if (!a.valid.empty() && !a.valid[t]) continue;
      for (int j = 0; j < J; ++j) {
        const Vector3d x = JointAt(a, t, j, J);
        if (!x.allFinite()) continue;
        lo = lo.cwiseMin(x);
        hi = hi.cwiseMax(x);
        ground_ = std::min(ground_, x.dot(up));
        any = true;
      }
    }
  if (!any) lo = hi = Vector3d::Zero(), ground_ = 0;
  camera_.Fit(lo, hi);
  bone_colors_.resize(J);
  for (int j = 0; j < J; ++j) bone_colors_[j] = ColorFor(skeleton_.names[j]);
  if (skeleton_.hand_joints.size() >= 10) {
    left_hand_ = HandOf(skeleton_, skeleton_.left_wrist);
    right_hand_ = HandOf(skeleton_, skeleton_.right_wrist);
  }
}

void SequenceRenderer::DrawGrid(cv::Mat* image) const {
  // Grid lines every 0.5 m on the ground plane, centred under the target.
  const Vector3d up = camera_.Up();
  // Ground axes: the horizontal world axes of this up convention.
  const Vector3d a = std::abs(up.z()) > 0.5 ? Vector3d(1, 0, 0) : Vector3d(0, 0, 1);
  const Vector3d b = up.cross(a);
  const Vector3d centre = camera_.target() - (camera_.target().dot(up) - ground_) * up;
  // The grid covers the framed region and a little more, in whole steps.
  const double step = 0.5;
  const double extent = step * std::ceil(std::clamp(1.6 * camera_.radius(), 1.0, 6.0) / step);
  for (double s = -extent; s <= extent + 1e-9; s += step) {
    for (int axis = 0; axis < 2; ++axis) {
      const Vector3d dir = axis == 0 ? a : b, off = axis == 0 ? b : a;
      const Vector3d p0 = centre + s * off - extent * dir, p1 = centre + s * off + extent * dir;
      double d0 = 0, d1 = 0;
      const Vector2d q0 = camera_.Project(p0, &d0), q1 = camera_.Project(p1, &d1);
      if (d0 < 0.1 || d1 < 0.1) continue;
      cv::line(*image, ToPoint(q0), ToPoint(q1), kGridColor, 1,
               options_.antialias ? cv::LINE_AA : cv::LINE_8);
    }
  }
}

void SequenceRenderer::DrawActor(int actor, int t, cv::Mat* image) const {
  const auto& a = sequence_.actors[actor];
  const int J = skeleton_.num_joints();
  const int line = options_.antialias ? cv::LINE_AA : cv::LINE_8;
  const Vector3d up = camera_.Up();
  if (options_.trajectory && t > 0) {
    std::vector<cv::Point> trace;
    for (int k = 0; k <= t; ++k) {
      if (!a.valid.empty() && !a.valid[k]) continue;
      const Vector3d r = JointAt(a, k, 0, J);
      if (!r.allFinite()) continue;
      trace.push_back(ToPoint(camera_.Project(r - (r.dot(up) - ground_) * up)));
    }
    if (trace.size() > 1) cv::polylines(*image, trace, false, Tint(kTrajectory, actor), 1, line);
  }
  if (!a.valid.empty() && !a.valid[t]) return;
  std::vector<Vector2d> px(J);
  std::vector<double> depth(J);
  std::vector<bool> ok(J);
  for (int j = 0; j < J; ++j) {
    const Vector3d x = JointAt(a, t, j, J);
    ok[j] = x.allFinite();
    if (ok[j]) px[j] = camera_.Project(x, &depth[j]);
    ok[j] = ok[j] && depth[j] > 0.05;
  }
  // Painter's order: far bones first so near limbs are drawn over them.
  std::vector<int> order;
  for (int j = 1; j < J; ++j)
    if (ok[j] && ok[skeleton_.parents[j]]) order.push_back(j);
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) {
    return depth[x] + depth[skeleton_.parents[x]] > depth[y] + depth[skeleton_.parents[y]];
  });
  const bool is_finger_joint_thin = skeleton_.hand_joints.size() >= 10;
  for (int j : order) {
    const bool finger = is_finger_joint_thin &&
                        std::find(skeleton_.hand_joints.begin(), skeleton_.hand_joints.end(), j) !=
                            skeleton_.hand_joints.end();
    const int thickness =
        finger ? std::max(1, options_.bone_thickness / 2) : options_.bone_thickness;
    cv::line(*image, ToPoint(px[j]), ToPoint(px[skeleton_.parents[j]]),
             Tint(bone_colors_[j], actor), thickness, line);
  }
  if (options_.joints && options_.joint_radius > 0)
    for (int j = 0; j < J; ++j)
      if (ok[j]) {
        const bool finger = std::find(skeleton_.hand_joints.begin(), skeleton_.hand_joints.end(),
                                      j) != skeleton_.hand_joints.end();
        if (finger && is_finger_joint_thin) continue;  // Fingers are drawn in the insets.
        cv::circle(*image, ToPoint(px[j]), options_.joint_radius, Tint(kText, actor), -1, line);
      }
}

void SequenceRenderer::DrawHandInsets(int t, cv::Mat* image) const {
  if (left_hand_.empty() && right_hand_.empty()) return;
  if (sequence_.actors.empty()) return;
  const auto& a = sequence_.actors[0];
  if (!a.valid.empty() && !a.valid[t]) return;
  const int J = skeleton_.num_joints();
  const int line = options_.antialias ? cv::LINE_AA : cv::LINE_8;
  const int size = std::max(48, std::min(options_.width, options_.height) / 4);
  const int margin = 8;
  // The subject's right hand appears on the image's left when facing us, so
  // its inset goes bottom-left; the left hand's bottom-right.
  const std::vector<int>* hands[2] = {&right_hand_, &left_hand_};
  const cv::Rect boxes[2] = {
      cv::Rect(margin, options_.height - size - margin, size, size),
      cv::Rect(options_.width - size - margin, options_.height - size - margin, size, size)};
  for (int h = 0; h < 2; ++h) {
    const auto& hand = *hands[h];
    if (hand.size() < 2) continue;
    // Hand joints in view space relative to the wrist.
    std::vector<Vector3d> v;
    double extent = 1e-3;
    const Vector3d wrist = camera_.ToView(JointAt(a, t, hand[0], J));
    bool finite = wrist.allFinite();
    for (int j : hand) {
      v.push_back(camera_.ToView(JointAt(a, t, j, J)) - wrist);
      finite = finite && v.back().allFinite();
      extent = std::max(extent, std::max(std::abs(v.back().x()), std::abs(v.back().y())));
    }
    if (!finite) continue;
    // Dotted box around the hand in the main view.
    std::vector<cv::Point> main_px;
    for (int j : hand) main_px.push_back(ToPoint(camera_.Project(JointAt(a, t, j, J))));
    cv::Rect around = cv::boundingRect(main_px);
    around -= cv::Point(6, 6);
    around += cv::Size(12, 12);
    DottedRect(image, around, kText);
    // The inset: white box, dotted frame, the hand magnified about its wrist.
    const cv::Rect& box = boxes[h];
    cv::rectangle(*image, box, cv::Scalar(255, 255, 255), -1);
    DottedRect(image, box, kText);
    const double scale = 0.42 * size / extent;
    const cv::Point2d c(box.x + 0.5 * box.width, box.y + 0.5 * box.height);
    auto inset = [&](const Vector3d& p) {
      return ToPoint(Vector2d(c.x + scale * p.x(), c.y - scale * p.y()));
    };
    for (size_t k = 1; k < hand.size(); ++k) {
      const int j = hand[k];
      const auto it = std::find(hand.begin(), hand.end(), skeleton_.parents[j]);
      if (it == hand.end()) continue;
      cv::line(*image, inset(v[k]), inset(v[it - hand.begin()]), bone_colors_[j], 2, line);
    }
    for (size_t k = 0; k < hand.size(); ++k) cv::circle(*image, inset(v[k]), 2, kText, -1, line);
    cv::putText(*image, h == 0 ? "R hand" : "L hand", {box.x + 4, box.y + 14},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, kText, 1, line);
  }
}

void SequenceRenderer::RenderFrame(int t, cv::Mat* image) const {
  if (t < 0 || t >= sequence_.num_frames)
    throw core::UsageError("frame " + std::to_string(t) + " outside [0, " +
                           std::to_string(sequence_.num_frames) + ")");
  image->create(options_.height, options_.width, CV_8UC3);
  image->setTo(kBackground);
  if (options_.grid) DrawGrid(image);
  // Far actors first.
  for (int p = static_cast<int>(sequence_.actors.size()) - 1; p >= 0; --p) DrawActor(p, t, image);
  if (options_.finger_insets) DrawHandInsets(t, image);
  const int line = options_.antialias ? cv::LINE_AA : cv::LINE_8;
  if (!title_.empty())
    cv::putText(*image, title_, {10, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.55, kText, 1, line);
  if (options_.frame_counter) {
    char text[48];
    std::snprintf(text, sizeof(text), "%d / %d", t + 1, sequence_.num_frames);
    int base = 0;
    const cv::Size sz = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, &base);
    cv::putText(*image, text, {options_.width - sz.width - 10, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
                kText, 1, line);
  }
}

cv::Mat SequenceRenderer::ContactSheet(int count, int columns, int tile_width) const {
  count = std::max(1, std::min(count, sequence_.num_frames));
  columns = std::max(1, std::min(columns, count));
  const int rows = (count + columns - 1) / columns;
  const int tile_height = tile_width * options_.height / options_.width;
  cv::Mat sheet(rows * tile_height, columns * tile_width, CV_8UC3, kBackground);
  cv::Mat frame, tile;
  for (int i = 0; i < count; ++i) {
    const int t = count == 1
                      ? 0
                      : static_cast<int>(std::lround(static_cast<double>(i) *
                                                     (sequence_.num_frames - 1) / (count - 1)));
    RenderFrame(t, &frame);
    cv::resize(frame, tile, cv::Size(tile_width, tile_height), 0, 0, cv::INTER_AREA);
    const cv::Rect where((i % columns) * tile_width, (i / columns) * tile_height, tile_width,
                         tile_height);
    tile.copyTo(sheet(where));
    cv::rectangle(sheet, where, cv::Scalar(200, 200, 200), 1);  // Separates the tiles.
  }
  return sheet;
}

cv::Mat SideBySide(const std::vector<cv::Mat>& images) {
  if (images.empty()) return cv::Mat();
  cv::Mat out;
  cv::hconcat(images, out);
  return out;
}

namespace {

// A temp path beside `path` keeping its extension (encoders pick by extension).
std::string TempBeside(const std::string& path) {
  const std::filesystem::path p(path);
  std::random_device rd;
  const std::string tag = std::to_string(rd() % 1000000);
  return (p.parent_path() / (p.stem().string() + ".tmp-" + tag + p.extension().string())).string();
}

// Whether the folder of `path` has under 1 MiB free: the encoder reports no
// write errors, so a failure there is taken for a full disk.
bool NearlyFull(const std::string& path) {
  std::error_code ec;
  const std::filesystem::space_info space =
      std::filesystem::space(std::filesystem::absolute(path).parent_path(), ec);
  return !ec && space.available < (uint64_t{1} << 20);
}

void CommitTemp(const std::string& tmp, const std::string& path) {
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw core::InputError(path, "", "cannot move the finished file into place");
  }
}

}  // namespace

void WriteImage(const std::string& path, const cv::Mat& image) {
  // Encoded in memory, then one atomic write: a full disk is an
  // EnvironmentError and never leaves a half picture.
  std::vector<uint8_t> bytes;
  bool ok = false;
  try {
    ok = cv::imencode(std::filesystem::path(path).extension().string(), image, bytes);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) throw core::InputError(path, "", "cannot encode an image of this extension (.png, .jpg)");
  core::WriteFileAtomic(path, bytes.data(), bytes.size());
}

void WriteVideo(const std::string& path, const std::vector<const SequenceRenderer*>& renderers,
                double fps) {
  if (renderers.empty()) throw core::UsageError("WriteVideo needs at least one sequence");
  int frames = 0;
  for (const auto* r : renderers) frames = std::max(frames, r->num_frames());
  std::vector<cv::Mat> parts(renderers.size());
  for (size_t i = 0; i < renderers.size(); ++i) renderers[i]->RenderFrame(0, &parts[i]);
  const cv::Mat first = SideBySide(parts);
  const std::string tmp = TempBeside(path);
  cv::VideoWriter writer(tmp, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, first.size());
  if (!writer.isOpened()) {
    if (NearlyFull(path)) throw core::EnvironmentError(path, ENOSPC, "opening the video encoder");
    throw core::InputError(path, "", "cannot open an MP4 encoder for this file (mp4v)");
  }
  for (int t = 0; t < frames; ++t) {
    for (size_t i = 0; i < renderers.size(); ++i)
      renderers[i]->RenderFrame(std::min(t, renderers[i]->num_frames() - 1), &parts[i]);
    writer.write(SideBySide(parts));
  }
  writer.release();
  // The encoder reports no write error: a full disk shows as a short file.
  // Read it back; a video short of frames is never moved into place.
  const auto fail = [&](const std::string& what) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    if (NearlyFull(path)) throw core::EnvironmentError(path, ENOSPC, "writing the video");
    throw core::InputError(path, "", what);
  };
  {
    cv::VideoCapture check(tmp);
    if (!check.isOpened()) fail("the video written cannot be read back");
    const double count = check.get(cv::CAP_PROP_FRAME_COUNT);
    if (count + 0.5 < frames)
      fail("the video written has " + std::to_string(static_cast<int>(count)) + " of " +
           std::to_string(frames) + " frames");
  }
  CommitTemp(tmp, path);
}

}  // namespace dsag::render
