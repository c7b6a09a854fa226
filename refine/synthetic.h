// Synthetic actor tracks for the refinement's tests and benchmarks: a smooth
// ground-truth motion (sinusoids in each body joint's tangent space, a hinge
// with a fixed axis across the bone per finger joint, a wandering root) and an estimate of it
// with the faults of a per-frame estimator: jitter on every rotation
// (isotropic, so fingers leave their hinge), an optional slow twist of the
// fingers about their bones, root jitter, gross outliers,
// missed frames and an optional long gap. Deterministic given the seed.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/sequence.h"
#include "core/skeleton.h"

namespace dsag::refine {

struct SyntheticTrackOptions {
  int64_t num_frames = 100;
  double fps = 30.0;
  // Truth.
  double body_amplitude_rad = 0.4;    // Peak of each of the two sinusoids per body joint.
  double max_frequency_hz = 1.2;      // Sinusoid frequencies are drawn in [0.2, this].
  double finger_amplitude_rad = 0.4;  // Peak of each finger angle's oscillation.
  // Estimate.
  double rotation_noise_deg = 3.0;  // Per-axis deviation of body rotation jitter.
  double finger_noise_deg = 5.0;    // Per-axis deviation of finger rotation jitter.
  double finger_twist_deg = 0.0;    // Peak of a slow (0.2-0.8 Hz) twist about each finger bone.
  double root_noise_m = 0.01;       // Per-axis deviation of root jitter.
  double joint_noise_m = 0.0;       // Extra jitter of the estimated joints beyond FK.
  double outlier_rate = 0.005;      // Fraction of (frame, body joint) with a gross error.
  double outlier_deg = 50.0;        // Angle of a gross error.
  double drop_rate = 0.02;          // Fraction of frames missed at random.
  int64_t gap_start = -1;           // First frame of a run of missed frames (-1: none).
  int64_t gap_frames = 0;
  uint32_t seed = 1;

  // "" when usable, else the reason.
  std::string Check() const;
};

struct SyntheticTrack {
  core::ActorMotion truth;     // All frames valid; joints = FK.
  core::ActorMotion observed;  // valid = 0 in missed frames, whose values stay finite.
  // Truth hinge axis of each finger joint, in FingerChains order, 3 per finger.
  std::vector<Eigen::Vector3d> finger_axes;
};

// Rest offsets are the built-in template (core/rest_template.h). Throws
// UsageError for invalid options or a skeleton without a template.
SyntheticTrack MakeSyntheticTrack(const core::Skeleton& skeleton,
                                  const SyntheticTrackOptions& options);

}  // namespace dsag::refine
