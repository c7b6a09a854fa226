// Single-axis structure of finger joints: which joints form fingers, and the
// best one-axis description of a joint's rotations over a track (used to
// initialise the finger stage and to measure how far rotations are off a
// hinge).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/skeleton.h"

namespace dsag::refine {

// The fingers of a skeleton: chains of three hand joints starting at a child
// of a wrist, each joint the only hand-joint child of the previous one (for
// smplh52 and smplx55: 10 chains, index to thumb, left hand first). Hand
// joints on no such chain (smpl24's hands, the dsag-release parents) are not
// fingers and refine like body joints.
std::vector<std::array<int, 3>> FingerChains(const core::Skeleton& skeleton);

// Angle theta maximising tr(R^T Exp(theta a)), i.e. the rotation about unit
// axis `a` closest to R (row-major) in the chordal sense; in (-pi, pi].
double BestAngleAbout(const double* R, const Eigen::Vector3d& a);

struct SingleAxisFit {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // Unit; oriented so the mean angle is >= 0.
  std::vector<double> angles;                       // Per frame; 0 where not used.
  double mean_off_axis_rad = 0;  // Mean geodesic angle between R_t and Exp(angle_t axis).
  int64_t frames = 0;            // Frames used.
};

// Fits one axis to T rotations (row-major 3x3 at `rotations + stride * t`):
// the principal direction of their logarithms (exact when they share an
// axis), then the best angle per frame. Frames with used[t] == 0 (or all when
// used is null) are skipped; with no frame the axis stays +x.
SingleAxisFit FitSingleAxis(const double* rotations, int64_t num_frames, int64_t stride,
                            const uint8_t* used);

}  // namespace dsag::refine
