// Reads VIBE's vibe_output.pkl (PROTOCOL.md §2; synth/vibe_writer.h documents
// the layout and the camera) into the common Detection form of
// prep/observation.h.
//
// Per track (dict key = VIBE's track id): pose (N,72) SMPL axis-angle,
// betas (N,10), joints3d (N,49,3) SPIN order, orig_cam (N,4) [sx, sy, tx, ty],
// bboxes (N,4) [cx, cy, w, h], frame_ids (N,). SMPL's joints 0..21 are
// SMPL-X's 0..21 (pose[:, :66] -> smplh52 body); SMPL's two hand joints are
// dropped and the fingers are the identity (has_fingers = false). VIBE gives
// no smplh52 joint positions, so Detection::joints stays empty.
//
// Root: VIBE's weak perspective x_ndc = sx (X + tx) seen by a real camera of
// focal F and width W puts the pelvis at depth Z = 2F / (sx W) and at
// X = pelvis.x + tx, Y = pelvis.y + ty, the pelvis taken from joints3d row
// VibeReadOptions::pelvis_row. Real VIBE's row 8 ("OP MidHip") is SMPL joint
// 0, the kinematic pelvis itself (SPIN's JOINT_MAP), so it is the default;
// row 39 ("Pelvis (MPII)") is a point regressed from the mesh near it.
//
// Height: SPIN rows 2..7 and 9..14 are SMPL's shoulders, elbows, wrists, hips,
// knees and ankles in real VIBE output; the summed lengths of the eight limb
// bones (upper arms, forearms, thighs, shins) over the same sum in
// core::RestOffsets' template at kDefaultHeightM, times kDefaultHeightM, is
// the height of the template subject with those limbs. Bone lengths do not
// change with the pose, so it is one estimate per detection.
#pragma once

#include <string>

#include "prep/observation.h"

namespace dsag::prep {

struct VibeReadOptions {
  CameraIntrinsics camera;  // The real camera (NTU's Kinect v2 colour camera by default).
  // joints3d row taken as the pelvis (see above): 8, SMPL's pelvis joint in
  // real VIBE files.
  int pelvis_row = 8;
  // Largest frame id accepted (a bound on what consumers allocate per frame;
  // NTU videos have at most 300 frames).
  int max_frame_index = 10000000;

  std::string Check() const;  // "" when sound, else the reason.
};

// The height estimate above from one detection's 49*3 SPIN joints (any
// frame of axes, metres); NaN when a limb is not finite.
double HeightFromSpinJoints(const double* spin_joints);

// Every detection of the file, sorted by (frame, track id). A track with a
// missing key, a wrong shape, arrays of different lengths, a non-finite
// pose, non-finite joints or camera, a non-positive scale or a negative frame
// id becomes an ObservationProblem ("track <id>"; reason missing_key,
// bad_shape, bad_rotation or bad_value) and the other tracks are read; so
// does a track repeating a frame id ("duplicate_frame"). Throws
// core::InputError naming the file when it cannot be read, is not a joblib
// / pickle file we accept, or its root is not a dict {int: dict};
// core::UsageError for invalid options.
VideoObservations ReadVibeVideo(const std::string& pkl_path, const std::string& video_name,
                                const VibeReadOptions& options);

}  // namespace dsag::prep
