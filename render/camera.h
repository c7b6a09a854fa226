// A virtual camera for drawing skeletons: orbit around a target with yaw and
// pitch, perspective or orthographic projection. World frame: metres, the up
// axis configurable (y-up by default, as the rest template in core/).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace dsag::render {

enum class Projection { kPerspective, kOrthographic };

struct CameraOptions {
  Projection projection = Projection::kPerspective;
  double yaw_deg = 30.0;    // Rotation about the up axis; 0 looks along -forward (at the face).
  double pitch_deg = 15.0;  // Elevation above the horizontal plane; positive looks down.
  double fov_deg = 40.0;    // Vertical field of view (perspective).
  // Up axis of the data: "y", "-y" (camera-frame estimator output), "z" or
  // "-z" (core::DetectUpAxis tells it from the data).
  std::string up = "y";
  bool Check(std::string* error) const;
};

class Camera {
 public:
  Camera(const CameraOptions& options, int width, int height);

  // Frames the axis-aligned box [lo, hi] (world) as seen from the camera so
  // that it fills 88% of the image's width or height (whichever binds): sets
  // the target to its centre and the distance/scale to fit.
  void Fit(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);
  // The same for a cloud of points (every joint of a sequence): tighter than
  // their box, whose corners waste the frame when seen at an angle.
  void FitPoints(const std::vector<Eigen::Vector3d>& points);

  // Pixel coordinates (x right, y down) of a world point; depth > 0 in front.
  Eigen::Vector2d Project(const Eigen::Vector3d& world, double* depth = nullptr) const;

  // The world point in view-space (x right, y up, z towards the viewer).
  Eigen::Vector3d ToView(const Eigen::Vector3d& world) const;

  // The up axis as a unit vector in world coordinates.
  Eigen::Vector3d Up() const { return up_; }

  int width() const { return width_; }
  int height() const { return height_; }
  const Eigen::Vector3d& target() const { return target_; }
  // Half-size in metres of the region Fit() framed.
  double radius() const { return radius_; }

 private:
  CameraOptions options_;
  int width_, height_;
  Eigen::Vector3d up_;
  Eigen::Matrix3d view_from_world_;  // Rows: right, up, back (towards viewer).
  Eigen::Vector3d target_ = Eigen::Vector3d::Zero();
  double distance_ = 4.0;  // Perspective: eye distance from the target.
  double focal_px_ = 500;  // Perspective focal length in pixels.
  double ortho_px_per_m_ = 150;
  double radius_ = 1.0;
};

}  // namespace dsag::render
