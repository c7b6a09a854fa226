// One canonicalisation of joint data for everything that looks at poses
// without knowing where they came from (render; the classifier and metrics
// are to use it too): which world axis is up.
//
// Estimator outputs in camera coordinates have y down (action2motion,
// ExPose's camera frame), mocap is often z up, datasets are y up. The up
// axis is the signed world axis along which the head lies furthest above the
// feet, taken as the median over the valid frames of every actor.
#pragma once

#include <string>

#include "core/sequence.h"
#include "core/skeleton.h"

namespace dsag::core {

struct UpAxisGuess {
  std::string axis;     // "y", "-y", "z" or "-z" ("" when it cannot be told)
  double margin = 0.0;  // metres the winning axis leads the runner-up by
  int frames = 0;       // frames that voted
};

// The up axis of `sequence` (joints of `skeleton`, which needs a "head" and a
// left and right foot or ankle). Empty axis when the skeleton lacks them, no
// frame is valid, or the head is not clearly above the feet (margin under
// 0.2 m: e.g. a lying pose).
UpAxisGuess DetectUpAxis(const Skeleton& skeleton, const Sequence& sequence);

// The rotation (row-major 3x3, into R) that turns data whose up axis is
// `axis` ("y", "-y", "z" or "-z") to +y up by a turn about x (z up: x stays,
// y becomes -z, the AMASS convention to SMPL's). false for another axis.
bool RotationToYUp(const std::string& axis, double* R);

}  // namespace dsag::core
