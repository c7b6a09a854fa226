#include "render/camera.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

namespace dsag::render {
namespace {

constexpr double kPi = 3.14159265358979323846;

// World forward axis for each up convention (the direction a figure in the
// rest template faces).
Eigen::Vector3d ForwardFor(const std::string& up) {
  if (up == "z") return Eigen::Vector3d(0, -1, 0);
  if (up == "-z") return Eigen::Vector3d(0, 1, 0);
  if (up == "-y") return Eigen::Vector3d(0, 0, -1);  // Camera frame: the subject faces the camera.
  return Eigen::Vector3d(0, 0, 1);
}

Eigen::Vector3d UpFor(const std::string& up) {
  if (up == "z") return Eigen::Vector3d(0, 0, 1);
  if (up == "-z") return Eigen::Vector3d(0, 0, -1);
  if (up == "-y") return Eigen::Vector3d(0, -1, 0);
  return Eigen::Vector3d(0, 1, 0);
}

}  // namespace

bool CameraOptions::Check(std::string* error) const {
  if (up != "y" && up != "-y" && up != "z" && up != "-z") {
    *error = "camera up axis must be y, -y, z or -z, found '" + up + "'";
    return false;
  }
  if (!(fov_deg > 1 && fov_deg < 170)) {
    *error = "camera fov_deg must lie in (1, 170)";
    return false;
  }
  if (!(std::abs(pitch_deg) < 89.9)) {
    *error = "camera pitch_deg must lie in (-89.9, 89.9)";
    return false;
  }
  return true;
}

Camera::Camera(const CameraOptions& options, int width, int height)
    : options_(options), width_(width), height_(height), up_(UpFor(options.up)) {
  // The eye sits in front of the figure (along +forward), orbited by yaw about
  // the up axis and raised by pitch.
  const Eigen::Vector3d forward = ForwardFor(options.up);
  const Eigen::AngleAxisd yaw(options.yaw_deg * kPi / 180, up_);
  const Eigen::Vector3d horizontal = yaw * forward;
  const Eigen::Vector3d right_h = up_.cross(horizontal).normalized();
  // Rotating the eye direction by -pitch about right_h raises it: positive
  // pitch looks down on the figure.
  const Eigen::AngleAxisd pitch(-options.pitch_deg * kPi / 180, right_h);
  const Eigen::Vector3d back = (pitch * horizontal).normalized();  // From target to eye.
  const Eigen::Vector3d right = up_.cross(back).normalized();
  const Eigen::Vector3d up = back.cross(right).normalized();
  // Right-handed view frame (x right, y up, z towards the eye). A figure
  // facing the camera shows its left side on the image's right, as in a photo.
  view_from_world_.row(0) = right.transpose();
  view_from_world_.row(1) = up.transpose();
  view_from_world_.row(2) = back.transpose();
  focal_px_ = 0.5 * height_ / std::tan(0.5 * options_.fov_deg * kPi / 180);
}

void Camera::Fit(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  std::vector<Eigen::Vector3d> corners;
  for (int c = 0; c < 8; ++c)
    corners.emplace_back((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(), (c & 4) ? hi.z() : lo.z());
  FitPoints(corners);
}

void Camera::FitPoints(const std::vector<Eigen::Vector3d>& points) {
  // The points seen from the camera (rotation only): their extent across and
  // up the image sets the scale, at least 0.4 m half-size so a still pose is
  // not blown up; they fill 88% of the width or height, whichever binds.
  Eigen::Vector3d vlo = Eigen::Vector3d::Constant(1e300), vhi = -vlo;
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d v = view_from_world_ * p;
    vlo = vlo.cwiseMin(v);
    vhi = vhi.cwiseMax(v);
  }
  if (points.empty()) vlo = vhi = Eigen::Vector3d::Zero();
  const Eigen::Vector3d vc = 0.5 * (vlo + vhi);
  target_ = view_from_world_.transpose() * vc;
  const double hx = std::max(0.4, 0.5 * (vhi.x() - vlo.x()));
  const double hy = std::max(0.4, 0.5 * (vhi.y() - vlo.y()));
  const double fill = 0.88;
  const double half_w = 0.5 * fill * width_, half_h = 0.5 * fill * height_;
  ortho_px_per_m_ = std::min(half_w / hx, half_h / hy);
  radius_ = std::max(hx, hy);
  // Perspective: every point must project inside; a point nearer the eye
  // (view z towards it) spreads more, so each one bounds the distance.
  distance_ = 0;
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d v = view_from_world_ * p - vc;
    distance_ = std::max(distance_, v.z() + focal_px_ * std::abs(v.x()) / half_w);
    distance_ = std::max(distance_, v.z() + focal_px_ * std::abs(v.y()) / half_h);
  }
  distance_ = std::max({distance_, focal_px_ * hx / half_w, focal_px_ * hy / half_h});
}

Eigen::Vector3d Camera::ToView(const Eigen::Vector3d& world) const {
  return view_from_world_ * (world - target_);
}

Eigen::Vector2d Camera::Project(const Eigen::Vector3d& world, double* depth) const {
  const Eigen::Vector3d v = ToView(world);
  const double cx = 0.5 * width_, cy = 0.5 * height_;
  if (options_.projection == Projection::kOrthographic) {
    if (depth) *depth = distance_ - v.z();
    return {cx + ortho_px_per_m_ * v.x(), cy - ortho_px_per_m_ * v.y()};
  }
  const double z = distance_ - v.z();  // Distance in front of the eye.
  if (depth) *depth = z;
  const double zc = std::max(z, 1e-3);
  return {cx + focal_px_ * v.x() / zc, cy - focal_px_ * v.y() / zc};
}

}  // namespace dsag::render
