// Errors of an estimated motion against the truth, for the refinement
// benchmark and for `dsag compare` (issue 4): root-aligned joint position
// error, acceleration error, and the single-axis finger measures.
#pragma once

#include <cstdint>
#include <limits>
#include <string>

#include "core/sequence.h"
#include "core/skeleton.h"

namespace dsag::refine {

struct EvaluationOptions {
  // A finger joint's hinge axis is compared only when the truth's angle about
  // it spans at least this much over the compared frames: a finger that does
  // not bend has no hinge to recover.
  double min_finger_range_deg = 10.0;

  // "" when usable, else the reason.
  std::string Check() const;
};

struct MotionErrors {
  int64_t frames = 0;         // Frames compared.
  int64_t accel_frames = 0;   // Compared frames whose two neighbours are compared too.
  int64_t finger_joints = 0;  // Finger joints with a fitted axis (off-axis measure).
  int64_t hinge_joints = 0;   // Of those, joints whose truth bends enough (axis measure).
  // Mean per-joint position error after root alignment (the root joint's
  // position subtracted per frame from both), millimetres.
  double mpjpe_mm = std::numeric_limits<double>::quiet_NaN();
  // The same over the body joints only, and over the finger joints only
  // (skeleton.hand_joints; NaN for a skeleton without fingers).
  double body_mpjpe_mm = std::numeric_limits<double>::quiet_NaN();
  double hand_mpjpe_mm = std::numeric_limits<double>::quiet_NaN();
  // Mean per-joint error of the second difference of root-aligned positions,
  // millimetres per frame^2 (the usual acceleration error of pose estimation).
  double accel_error_mm = std::numeric_limits<double>::quiet_NaN();
  // Mean geodesic distance of the estimate's finger rotations to their best
  // single-axis fit (single_axis.h), degrees.
  double finger_off_axis_deg = std::numeric_limits<double>::quiet_NaN();
  // Mean angle between the estimate's and the truth's fitted finger axes over
  // the hinge joints, degrees, in [0, 90] (an axis and its opposite are the
  // same hinge).
  double axis_error_deg = std::numeric_limits<double>::quiet_NaN();
};

// Compares one actor of the same skeleton and length as the truth, using the
// stored joints (T*J*3) and, for the finger measures, the rotations. Frames
// compared: valid in both and, when `mask` (T flags) is given, set there.
// Throws InputError (source "estimate" or "truth") for arrays whose sizes do
// not fit. Finger measures stay NaN without rotations or finger chains.
MotionErrors CompareActor(const core::Skeleton& skeleton, const core::ActorMotion& estimate,
                          const core::ActorMotion& truth, const uint8_t* mask = nullptr,
                          const EvaluationOptions& options = {});

// Means over many tracks, each measure weighted by its own count (frames,
// accel_frames, finger_joints, hinge_joints).
class ErrorAccumulator {
 public:
  void Add(const MotionErrors& e);
  MotionErrors Mean() const;

 private:
  MotionErrors sum_;
  double mpjpe_ = 0, body_ = 0, hand_ = 0, accel_ = 0, off_axis_ = 0, axis_ = 0;
  int64_t hand_frames_ = 0;
};

}  // namespace dsag::refine
