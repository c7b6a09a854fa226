#include "render/camera.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace dsag::render {
namespace {

constexpr double kPi = 3.14159265358979323846;

// World forward axis for each up convention (the direction a figure in the
// rest template faces).
Eigen::Vector3d ForwardFor(const std::string& up) {
  if (up == "z") return Eigen::Vector3d(0, -1, 0);
  if (up == "-y") return Eigen::Vector3d(0, 0, -1);  // Camera frame: the subject faces the camera.
  return Eigen::Vector3d(0, 0, 1);
}

Eigen::Vector3d UpFor(const std::string& up) {
  if (up == "z") return Eigen::Vector3d(0, 0, 1);
  if (up == "-y") return Eigen::Vector3d(0, -1, 0);
  return Eigen::Vector3d(0, 1, 0);
}

}  // namespace

bool CameraOptions::Check(std::string* error) const {
  if (up != "y" && up != "-y" && up != "z") {
    *error = "camera up axis must be y, -y or z, found '" + up + "'";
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
  target_ = 0.5 * (lo + hi);
  // Half the largest side of the box (the diagonal wastes a third of the
  // frame on an upright figure), at least 0.5 m so a still pose is not huge.
  const double radius = std::max(0.5, 0.55 * (hi - lo).maxCoeff());
  const double fill = 0.85;
  const double half_extent_px = 0.5 * fill * std::min(width_, height_);
  ortho_px_per_m_ = half_extent_px / radius;
  radius_ = radius;
  distance_ = radius * focal_px_ / half_extent_px + radius;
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
