// Per-sequence measurements the prep pipeline stores (the filter_* columns)
// and compares with the config's thresholds: view angle, closeness of two
// actors, outlier frames, gaps.
//
// They work on core::ActorMotion in a right-handed frame with the camera at
// the origin (the estimators' camera frame; any axes): `joints` are the
// absolute forward-kinematics positions, root included (core/kinematics.h),
// and only frames with valid[t] != 0 are read. Each function throws
// InputError (source "actor motion") when the arrays' sizes disagree with
// valid.size() and the joint count.
#pragma once

#include <string>
#include <vector>

#include "core/sequence.h"
#include "core/skeleton.h"

namespace dsag::prep {

// Angle in [0, 180] degrees between the body's forward vector and the
// direction from the pelvis to the camera (-pelvis), median over the valid
// frames; 0 is a person facing the camera. Forward is the normal of the
// hips/spine plane, (left_hip - right_hip) x (spine3 - pelvis) (neck when the
// skeleton has no spine3), which points the way the body faces (+z in the
// rest template, whose +x is the subject's left and +y up). Frames where the
// normal degenerates are skipped; NaN when no frame is left. Throws
// UsageError when the skeleton lacks pelvis, left_hip, right_hip or both
// spine3 and neck.
double FacingAngleDeg(const core::Skeleton& skeleton, const core::ActorMotion& motion);

// The same for a pair of actors, whose front is the scene's rather than
// either body's (two actors mostly face each other): the angle in [0, 90]
// degrees between the direction from their midpoint to the camera and the
// normal of the vertical plane through both pelvises ("vertical" is the mean
// pelvis-to-spine direction of the two), median over the frames both are
// valid. 0: the actors are side by side in the image, as in a front view;
// 90: one behind the other. NaN when no frame is usable. Throws UsageError
// like FacingAngleDeg.
double PairFacingAngleDeg(const core::Skeleton& skeleton, const core::ActorMotion& a,
                          const core::ActorMotion& b);

// Per frame where both actors are valid, the smallest distance between any
// of the first num_joints joints of a and any of b; then the `quantile`
// (in [0, 1], linear between order statistics; 0 = the minimum) over those
// frames, so one noisy frame does not decide it. Metres; NaN when the actors
// share no valid frame. Throws UsageError for a quantile outside [0, 1] or
// num_joints < 1.
double MinActorDistanceM(const core::ActorMotion& a, const core::ActorMotion& b, int num_joints,
                         double quantile);

struct OutlierOptions {
  // Neighbours compared on each side: the nearest valid frames, up to this
  // many before and after (gaps are skipped over).
  int window = 3;
  // A body joint deviates when its rotation is more than this from the value
  // its neighbours interpolate at the frame: the i-th neighbour before and
  // the i-th after, median over i, so one outlier neighbour spoils one pair
  // only. At a sequence end, pairs of the neighbours on the one side
  // extrapolate instead (a single neighbour is compared directly; the root,
  // whose depth is too noisy to extrapolate, is compared with each)...
  double rotation_threshold_deg = 30.0;
  // ...and a frame is an outlier when at least this many body joints do...
  int min_joints = 2;
  // ...or its root is more than this from the interpolated root (monocular
  // depth noise is about 6 cm; a wrong estimate jumps tens of cm).
  double root_threshold_m = 0.25;

  // "" when sound, else the reason.
  std::string Check() const;
};

// Per frame: 1 where a valid frame's estimate jumps away from its temporal
// neighbourhood and back (see OutlierOptions), 0 elsewhere (invalid frames
// are 0). Three passes: each judges every frame again without the frames
// the previous one flagged as neighbours, so an outlier does not make the
// frames next to it look wrong. A valid frame with no valid neighbour is
// never flagged. Throws UsageError for invalid options, InputError when
// rotations_6d or root disagree with valid.size() and the skeleton's joints.
std::vector<uint8_t> OutlierFrames(const core::Skeleton& skeleton, const core::ActorMotion& motion,
                                   const OutlierOptions& options);

// Flagged frames / valid frames; NaN when no frame is valid.
double OutlierFraction(const core::Skeleton& skeleton, const core::ActorMotion& motion,
                       const OutlierOptions& options);

// The longest run of invalid frames between the first and the last valid
// frame (0 when none, or no frame is valid).
int LongestGapFrames(const core::ActorMotion& motion);

// Number of valid frames.
int ObservedFrames(const core::ActorMotion& motion);

}  // namespace dsag::prep
