#include "prep/observation.h"

#include <cmath>

namespace dsag::prep {

std::string CameraIntrinsics::Check() const {
  if (!(std::isfinite(focal_px) && focal_px > 0)) return "camera.focal_px must be positive";
  // Kinect v2's 1920 x 1080 is far inside; the bound keeps pixel arithmetic
  // in int range.
  if (image_width < 1 || image_width > 100000) return "camera.image_width must be in [1, 100000]";
  if (image_height < 1 || image_height > 100000)
    return "camera.image_height must be in [1, 100000]";
  return "";
}

}  // namespace dsag::prep
