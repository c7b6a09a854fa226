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

#include <spdlog/spdlog.h>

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

// The second actor's body in its own hues (left teal, right orange, spine
// purple), so two people never look alike; fingers keep their colours. A
// third or later actor is a lighter tint of the second.
const cv::Scalar kLeft2(150, 140, 0), kRight2(0, 130, 245), kSpine2(150, 60, 150);

cv::Scalar Tint(const cv::Scalar& c, int actor) {
  if (actor == 0) return c;
  cv::Scalar out = c;
  if (c == kLeft) out = kLeft2;
  if (c == kRight) out = kRight2;
  if (c == kSpine) out = kSpine2;
  if (c == kText) out = cv::Scalar(110, 50, 110);
  if (actor == 1) return out;
  const double a = 0.45;
  return cv::Scalar(out[0] + a * (255 - out[0]), out[1] + a * (255 - out[1]),
                    out[2] + a * (255 - out[2]));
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

}  // namespace

// What a frame is drawn on: raster pixels (OpenCV) or SVG elements, through
// the same calls, so a picture and a paper figure show the same thing.
class Canvas {
 public:
  virtual ~Canvas() = default;
  virtual void Line(const Vector2d& a, const Vector2d& b, const cv::Scalar& color, double thickness) = 0;
  virtual void Polyline(const std::vector<Vector2d>& points, const cv::Scalar& color, double thickness) = 0;
  virtual void Circle(const Vector2d& c, double radius, const cv::Scalar& color) = 0;  // filled
  virtual void FillRect(double x, double y, double w, double h, const cv::Scalar& color) = 0;
  // Text with its baseline's left end at (x, y), Hershey-simplex scale `scale`.
  virtual void Text(const std::string& text, double x, double y, double scale, const cv::Scalar& color) = 0;
  // Width of `text` at `scale` (the same metric on both canvases).
  static double TextWidth(const std::string& text, double scale) {
    int base = 0;
    return cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base).width;
  }
  void DottedRect(double x, double y, double w, double h, const cv::Scalar& color) {
    const double dash = 4;
    for (double u = x; u < x + w; u += 2 * dash) {
      const double u2 = std::min(u + dash, x + w);
      Line({u, y}, {u2, y}, color, 1);
      Line({u, y + h}, {u2, y + h}, color, 1);
    }
    for (double v = y; v < y + h; v += 2 * dash) {
      const double v2 = std::min(v + dash, y + h);
      Line({x, v}, {x, v2}, color, 1);
      Line({x + w, v}, {x + w, v2}, color, 1);
    }
  }
};

namespace {

class RasterCanvas : public Canvas {
 public:
  RasterCanvas(cv::Mat* image, bool antialias)
      : image_(image), line_(antialias ? cv::LINE_AA : cv::LINE_8) {}
  void Line(const Vector2d& a, const Vector2d& b, const cv::Scalar& color, double thickness) override {
    cv::line(*image_, ToPoint(a), ToPoint(b), color, std::max(1, static_cast<int>(thickness)), line_);
  }
  void Polyline(const std::vector<Vector2d>& points, const cv::Scalar& color, double thickness) override {
    std::vector<cv::Point> px;
    for (const Vector2d& p : points) px.push_back(ToPoint(p));
    cv::polylines(*image_, px, false, color, std::max(1, static_cast<int>(thickness)), line_);
  }
  void Circle(const Vector2d& c, double radius, const cv::Scalar& color) override {
    cv::circle(*image_, ToPoint(c), std::max(1, static_cast<int>(std::lround(radius))), color, -1, line_);
  }
  void FillRect(double x, double y, double w, double h, const cv::Scalar& color) override {
    cv::rectangle(*image_, cv::Rect(static_cast<int>(x), static_cast<int>(y), static_cast<int>(w),
                                    static_cast<int>(h)),
                  color, -1);
  }
  void Text(const std::string& text, double x, double y, double scale, const cv::Scalar& color) override {
    cv::putText(*image_, text, ToPoint({x, y}), cv::FONT_HERSHEY_SIMPLEX, scale, color, 1, line_);
  }

 private:
  cv::Mat* image_;
  int line_;
};

std::string SvgColor(const cv::Scalar& bgr) {
  char out[8];
  std::snprintf(out, sizeof(out), "#%02x%02x%02x", static_cast<int>(bgr[2]) & 255,
                static_cast<int>(bgr[1]) & 255, static_cast<int>(bgr[0]) & 255);
  return out;
}

std::string SvgEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else if (c == '"') out += "&quot;";
    else out += c;
  }
  return out;
}

// SVG elements, appended to `out` (coordinates with 0.1 px precision).
class SvgCanvas : public Canvas {
 public:
  explicit SvgCanvas(std::string* out) : out_(out) {}
  void Line(const Vector2d& a, const Vector2d& b, const cv::Scalar& color, double thickness) override {
    Append("<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" stroke-width=\"%.1f\" "
           "stroke-linecap=\"round\"/>\n",
           a.x(), a.y(), b.x(), b.y(), SvgColor(color).c_str(), thickness);
  }
  void Polyline(const std::vector<Vector2d>& points, const cv::Scalar& color, double thickness) override {
    std::string pts;
    char buf[48];
    for (const Vector2d& p : points) {
      std::snprintf(buf, sizeof(buf), "%.1f,%.1f ", p.x(), p.y());
      pts += buf;
    }
    *out_ += "<polyline fill=\"none\" stroke=\"" + SvgColor(color) + "\" stroke-width=\"" +
             std::to_string(thickness) + "\" points=\"" + pts + "\"/>\n";
  }
  void Circle(const Vector2d& c, double radius, const cv::Scalar& color) override {
    Append("<circle cx=\"%.1f\" cy=\"%.1f\" r=\"%.1f\" fill=\"%s\"/>\n", c.x(), c.y(), radius,
           SvgColor(color).c_str());
  }
  void FillRect(double x, double y, double w, double h, const cv::Scalar& color) override {
    Append("<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"%s\"/>\n", x, y, w, h,
           SvgColor(color).c_str());
  }
  void Text(const std::string& text, double x, double y, double scale, const cv::Scalar& color) override {
    // Hershey simplex at scale s is about 22 s px from baseline to cap.
    Append("<text x=\"%.1f\" y=\"%.1f\" font-family=\"Helvetica, Arial, sans-serif\" "
           "font-size=\"%.1f\" fill=\"%s\">",
           x, y, 30.0 * scale, SvgColor(color).c_str());
    *out_ += SvgEscape(text) + "</text>\n";
  }

 private:
  template <typename... Args>
  void Append(const char* format, Args... args) {
    char buf[512];
    std::snprintf(buf, sizeof(buf), format, args...);
    *out_ += buf;
  }
  std::string* out_;
};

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
  std::vector<Vector3d> points;
  ground_ = std::numeric_limits<double>::max();
  const Vector3d up = camera_.Up();
  for (const auto& a : sequence_.actors)
    for (int t = 0; t < sequence_.num_frames; ++t) {
      if (!a.valid.empty() && !a.valid[t]) continue;
      for (int j = 0; j < J; ++j) {
        const Vector3d x = JointAt(a, t, j, J);
        if (!x.allFinite()) continue;
        points.push_back(x);
        ground_ = std::min(ground_, x.dot(up));
      }
    }
  if (points.empty()) ground_ = 0;
  camera_.FitPoints(points);
  bone_colors_.resize(J);
  for (int j = 0; j < J; ++j) bone_colors_[j] = ColorFor(skeleton_.names[j]);
  if (skeleton_.hand_joints.size() >= 10) {
    left_hand_ = HandOf(skeleton_, skeleton_.left_wrist);
    right_hand_ = HandOf(skeleton_, skeleton_.right_wrist);
  }
}

void SequenceRenderer::DrawGrid(Canvas& canvas) const {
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
      canvas.Line(q0, q1, kGridColor, 1);
    }
  }
}

void SequenceRenderer::DrawActor(int actor, int t, Canvas& canvas) const {
  const auto& a = sequence_.actors[actor];
  const int J = skeleton_.num_joints();
  const Vector3d up = camera_.Up();
  if (options_.trajectory && t > 0) {
    std::vector<Vector2d> trace;
    for (int k = 0; k <= t; ++k) {
      if (!a.valid.empty() && !a.valid[k]) continue;
      const Vector3d r = JointAt(a, k, 0, J);
      if (!r.allFinite()) continue;
      trace.push_back(camera_.Project(r - (r.dot(up) - ground_) * up));
    }
    if (trace.size() > 1) canvas.Polyline(trace, Tint(kTrajectory, actor), 1);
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
    canvas.Line(px[j], px[skeleton_.parents[j]], Tint(bone_colors_[j], actor), thickness);
  }
  if (options_.joints && options_.joint_radius > 0)
    for (int j = 0; j < J; ++j)
      if (ok[j]) {
        const bool finger = std::find(skeleton_.hand_joints.begin(), skeleton_.hand_joints.end(),
                                      j) != skeleton_.hand_joints.end();
        if (finger && is_finger_joint_thin) continue;  // Fingers are drawn in the insets.
        canvas.Circle(px[j], options_.joint_radius, Tint(kText, actor));
      }
}

void SequenceRenderer::DrawHandInsets(int t, Canvas& canvas) const {
  if (left_hand_.empty() && right_hand_.empty()) return;
  if (sequence_.actors.empty()) return;
  const auto& a = sequence_.actors[0];
  if (!a.valid.empty() && !a.valid[t]) return;
  const int J = skeleton_.num_joints();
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
    Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
    for (int j : hand) {
      const Vector2d q = camera_.Project(JointAt(a, t, j, J));
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    canvas.DottedRect(std::round(lo.x()) - 6, std::round(lo.y()) - 6, std::round(hi.x() - lo.x()) + 12,
                      std::round(hi.y() - lo.y()) + 12, kText);
    // The inset: white box, dotted frame, the hand magnified about its wrist.
    const cv::Rect& box = boxes[h];
    canvas.FillRect(box.x, box.y, box.width, box.height, cv::Scalar(255, 255, 255));
    canvas.DottedRect(box.x, box.y, box.width, box.height, kText);
    const double scale = 0.42 * size / extent;
    const Vector2d c(box.x + 0.5 * box.width, box.y + 0.5 * box.height);
    auto inset = [&](const Vector3d& p) { return Vector2d(c.x() + scale * p.x(), c.y() - scale * p.y()); };
    for (size_t k = 1; k < hand.size(); ++k) {
      const int j = hand[k];
      const auto it = std::find(hand.begin(), hand.end(), skeleton_.parents[j]);
      if (it == hand.end()) continue;
      canvas.Line(inset(v[k]), inset(v[it - hand.begin()]), bone_colors_[j], 2);
    }
    for (size_t k = 0; k < hand.size(); ++k) canvas.Circle(inset(v[k]), 2, kText);
    canvas.Text(h == 0 ? "R hand" : "L hand", box.x + 4, box.y + 14, 0.4, kText);
  }
}

void SequenceRenderer::DrawLegend(Canvas& canvas) const {
  // "actor 1  L R body   actor 2  L R body", each swatch in its colour.
  const double scale = 0.45;
  double x = 10;
  const double y = 44;
  for (int p = 0; p < static_cast<int>(sequence_.actors.size()) && p < 4; ++p) {
    const std::string label = "actor " + std::to_string(p + 1);
    canvas.Text(label, x, y, scale, Tint(kText, p));
    x += Canvas::TextWidth(label, scale) + 6;
    const std::pair<const char*, cv::Scalar> parts[3] = {{"L", kLeft}, {"R", kRight}, {"body", kSpine}};
    for (const auto& [name, color] : parts) {
      canvas.Line({x, y - 4}, {x + 14, y - 4}, Tint(color, p), 3);
      x += 17;
      canvas.Text(name, x, y, 0.38, kText);
      x += Canvas::TextWidth(name, 0.38) + 8;
    }
    x += 10;
  }
}

void SequenceRenderer::Draw(int t, Canvas& canvas) const {
  if (t < 0 || t >= sequence_.num_frames)
    throw core::UsageError("frame " + std::to_string(t) + " outside [0, " +
                           std::to_string(sequence_.num_frames) + ")");
  canvas.FillRect(0, 0, options_.width, options_.height, kBackground);
  if (options_.grid) DrawGrid(canvas);
  // Far actors first.
  for (int p = static_cast<int>(sequence_.actors.size()) - 1; p >= 0; --p) DrawActor(p, t, canvas);
  if (options_.finger_insets) DrawHandInsets(t, canvas);
  char counter[48] = "";
  if (options_.frame_counter)
    std::snprintf(counter, sizeof(counter), "%d / %d", t + 1, sequence_.num_frames);
  const double counter_width = options_.frame_counter ? Canvas::TextWidth(counter, 0.5) + 20 : 0;
  if (!title_.empty()) {
    // The title shrinks, then is cut, to leave the frame counter its room.
    const double room = options_.width - counter_width - 20;
    double scale = 0.55;
    while (scale > 0.36 && Canvas::TextWidth(title_, scale) > room) scale -= 0.04;
    std::string title = title_;
    if (Canvas::TextWidth(title, scale) > room)
      while (title.size() > 3 && Canvas::TextWidth(title + "..", scale) > room) title.pop_back();
    canvas.Text(title == title_ ? title : title + "..", 10, 22, scale, kText);
  }
  if (sequence_.actors.size() > 1) DrawLegend(canvas);
  if (options_.frame_counter)
    canvas.Text(counter, options_.width - Canvas::TextWidth(counter, 0.5) - 10, 22, 0.5, kText);
}

void SequenceRenderer::RenderFrame(int t, cv::Mat* image) const {
  image->create(options_.height, options_.width, CV_8UC3);
  RasterCanvas canvas(image, options_.antialias);
  Draw(t, canvas);
}

std::vector<int> SequenceRenderer::SheetFrames(int count) const {
  count = std::max(1, std::min(count, sequence_.num_frames));
  std::vector<int> out;
  for (int i = 0; i < count; ++i)
    out.push_back(count == 1 ? 0
                             : static_cast<int>(std::lround(static_cast<double>(i) *
                                                            (sequence_.num_frames - 1) / (count - 1))));
  return out;
}

std::string SvgSheet(const std::vector<const SequenceRenderer*>& renderers, int count, int columns) {
  if (renderers.empty()) throw core::UsageError("SvgSheet needs at least one sequence");
  // Each renderer's sheet, side by side; tiles at the renderer's frame size.
  std::string body;
  double x0 = 0, height = 0;
  int clip = 0;
  for (const SequenceRenderer* r : renderers) {
    const std::vector<int> frames = r->SheetFrames(count);
    const int cols = std::max(1, std::min(columns, static_cast<int>(frames.size())));
    const int rows = (static_cast<int>(frames.size()) + cols - 1) / cols;
    const int w = r->options().width, h = r->options().height;
    for (size_t i = 0; i < frames.size(); ++i) {
      const double x = x0 + (i % cols) * w, y = (i / cols) * static_cast<double>(h);
      char head[256];
      std::snprintf(head, sizeof(head),
                    "<clipPath id=\"t%d\"><rect width=\"%d\" height=\"%d\"/></clipPath>\n"
                    "<g transform=\"translate(%.0f,%.0f)\" clip-path=\"url(#t%d)\">\n",
                    clip, w, h, x, y, clip);
      body += head;
      SvgCanvas canvas(&body);
      r->Draw(frames[i], canvas);
      std::snprintf(head, sizeof(head),
                    "<rect width=\"%d\" height=\"%d\" fill=\"none\" stroke=\"#c8c8c8\"/>\n</g>\n", w, h);
      body += head;
      ++clip;
    }
    x0 += cols * w;
    height = std::max(height, static_cast<double>(rows * h));
  }
  char head[256];
  std::snprintf(head, sizeof(head),
                "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%.0f\" height=\"%.0f\" "
                "viewBox=\"0 0 %.0f %.0f\">\n",
                x0, height, x0, height);
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n" + std::string(head) + body + "</svg>\n";
}

cv::Mat SequenceRenderer::ContactSheet(int count, int columns, int tile_width) const {
  const std::vector<int> frames = SheetFrames(count);
  count = static_cast<int>(frames.size());
  columns = std::max(1, std::min(columns, count));
  const int rows = (count + columns - 1) / columns;
  const int tile_height = tile_width * options_.height / options_.width;
  cv::Mat sheet(rows * tile_height, columns * tile_width, CV_8UC3, kBackground);
  cv::Mat frame, tile;
  for (int i = 0; i < count; ++i) {
    RenderFrame(frames[i], &frame);
    if (frame.cols == tile_width && frame.rows == tile_height)
      tile = frame;
    else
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

std::string WriteVideo(const std::string& path,
                       const std::vector<const SequenceRenderer*>& renderers, double fps) {
  if (renderers.empty()) throw core::UsageError("WriteVideo needs at least one sequence");
  int frames = 0;
  for (const auto* r : renderers) frames = std::max(frames, r->num_frames());
  std::vector<cv::Mat> parts(renderers.size());
  for (size_t i = 0; i < renderers.size(); ++i) renderers[i]->RenderFrame(0, &parts[i]);
  const cv::Mat first = SideBySide(parts);
  const std::string tmp = TempBeside(path);
  // H.264 (avc1) plays inline in browsers; OpenCV's FFmpeg backend offers it
  // where FFmpeg has an H.264 encoder. Else MPEG-4 Part 2 (mp4v), said so.
  // Odd sizes are refused by H.264 encoders: the frame is padded to even.
  cv::Size size = first.size();
  size.width += size.width % 2;
  size.height += size.height % 2;
  std::string codec = "h264";
  cv::VideoWriter writer;
  {
    // FFmpeg reports an encoder it lacks on stderr itself; keep our stderr ours.
    writer.open(tmp, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), fps, size);
  }
  if (!writer.isOpened()) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    codec = "mpeg4";
    writer.open(tmp, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, size);
    if (writer.isOpened())
      spdlog::warn("{}: no H.264 encoder in this OpenCV/FFmpeg; wrote MPEG-4 Part 2 (mp4v), "
                   "which browsers do not play inline",
                   path);
  }
  if (!writer.isOpened()) {
    if (NearlyFull(path)) throw core::EnvironmentError(path, ENOSPC, "opening the video encoder");
    throw core::InputError(path, "", "cannot open an MP4 encoder for this file (avc1 or mp4v)");
  }
  cv::Mat padded;
  for (int t = 0; t < frames; ++t) {
    for (size_t i = 0; i < renderers.size(); ++i)
      renderers[i]->RenderFrame(std::min(t, renderers[i]->num_frames() - 1), &parts[i]);
    const cv::Mat frame = SideBySide(parts);
    if (frame.size() == size) {
      writer.write(frame);
    } else {
      cv::copyMakeBorder(frame, padded, 0, size.height - frame.rows, 0, size.width - frame.cols,
                         cv::BORDER_CONSTANT, kBackground);
      writer.write(padded);
    }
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
  return codec;
}

}  // namespace dsag::render
