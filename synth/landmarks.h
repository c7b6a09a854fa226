// Extra joints the estimators report beyond the kinematic ones, derived from
// a posed SMPL-X skeleton without any body model: ExPose's 127-row `joints`
// and VIBE/SPIN's 49-row `joints3d` (PROTOCOL.md §2).
//
// The real estimators regress these from mesh vertices; we have no mesh, so
// each landmark is a fixed point of a joint's frame (scaled with the
// subject's height), e.g. a fingertip is the last finger joint plus 0.8 of
// that joint's own bone along its direction, the nose sits 11 cm in front of
// the head joint. They move rigidly with the skeleton, which is what a
// consumer of these files may rely on; they are not anatomically fitted.
#pragma once

#include <vector>

namespace dsag::synth {

// A posed SMPL-X (55-joint) skeleton of one frame, in any frame of axes:
// positions 55*3, global rotations 55*9 (row-major), rest offsets 55*3 in the
// template frame (+y up, +x left, +z forward), and the subject's height.
struct PosedSmplx {
  const float* positions = nullptr;
  const float* global_rotations = nullptr;
  const double* rest_offsets = nullptr;
  double height_m = 1.70;
};

// ExPose's joints without the face contour: the 55 kinematic joints (rows
// 0..54), then 21 landmarks in smplx's order (nose, right/left eye, right/left
// ear, left big toe, left small toe, left heel, right big toe, right small
// toe, right heel, left thumb/index/middle/ring/pinky tips, right tips) and
// 51 face landmarks (brows 10, nose 9, eyes 12, lips 20). 127*3 values.
inline constexpr int kExposeJoints = 127;
std::vector<float> ExposeJoints(const PosedSmplx& body);

// SPIN's 49 joints as VIBE writes joints3d: OpenPose BODY_25 (nose, neck,
// right shoulder/elbow/wrist, left shoulder/elbow/wrist, mid hip, right
// hip/knee/ankle, left hip/knee/ankle, right/left eye, right/left ear, left
// big toe, small toe, heel, right big toe, small toe, heel), then SPIN's 24
// extra joints (right ankle, knee, hip, left hip, knee, ankle, right wrist,
// elbow, shoulder, left shoulder, elbow, wrist, neck (LSP), head top (LSP),
// pelvis (MPII), thorax (MPII), spine (H36M), jaw (H36M), head (H36M), nose,
// left eye, right eye, left ear, right ear). 49*3 values.
inline constexpr int kSpinJoints = 49;
std::vector<float> SpinJoints(const PosedSmplx& body);

}  // namespace dsag::synth
