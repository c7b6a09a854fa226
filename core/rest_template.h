// Built-in rest pose templates of our own, from anthropometric proportions
// (segment lengths as fractions of standing height, after Winter,
// "Biomechanics and Motor Control of Human Movement", 4th ed., Fig. 4.1),
// used when neither a body-model file nor estimator joints give the rest
// offsets (PROTOCOL.md §1).
//
// Frame of the template (the SMPL canonical frame): metres, origin at the
// pelvis joint, +y up, +x towards the subject's left, +z forward (the way the
// subject faces). Pose: T-pose, legs straight down, arms straight along +x
// (left) and -x (right), palms down, fingers straight and together, thumbs
// pointing forward. Left and right are exact mirror images in x.
#pragma once

#include <vector>

#include "core/skeleton.h"

namespace dsag::core {

// Height of the default template subject (about the adult mean of NTU
// performers).
constexpr double kDefaultHeightM = 1.70;

// Rest joint positions, J*3 metres in the template frame, for smplh52 (either
// compat variant), smplx55 and smpl24; everything scales linearly with
// height_m. Throws UsageError for ntu25 (no template: Kinect joints are not
// SMPL joints) and for a height outside [0.3, 3] m.
std::vector<double> RestJointPositions(const Skeleton& skeleton, double height_m = kDefaultHeightM);

// Rest offsets, J*3 metres: child minus parent position in the template (the
// parent's rest frame is the template frame, all rest rotations being the
// identity), with offset_0 = 0. With the dsag-release parents the offsets
// follow those parents, so FK still places every joint where the template
// does.
std::vector<double> RestOffsets(const Skeleton& skeleton, double height_m = kDefaultHeightM);

}  // namespace dsag::core
