// Writes synthetic detections the way ExPose's demo (--save-params) writes
// them (PROTOCOL.md §2): one np.savez_compressed archive per detection,
//   <video dir>/<image>_<idx:03d>/<image>_<idx:03d>_params.npz
// where <image> is the image file name ExPose read, with its extension
// (<video>_frame_<frame:06d>.jpg, frame 0-based), and idx counts every
// detection of the run (one run per video), in frame order and, within a
// frame, in detector order; fname holds "<image>_<idx:03d>".
//
// Members, in ExPose's order: fname (0-d <U); the final stage's outputs,
// float32 with the batch axis removed: global_orient (1,3,3), body_pose
// (21,3,3), left_hand_pose and right_hand_pose (15,3,3), jaw_pose (1,3,3),
// betas (10,), expression (10,), full_pose (55,3,3), joints (127,3) (rows
// 0..54 the kinematic joints, then the landmarks of synth_landmarks.h),
// vertices (10475,3), proj_joints (127,2), v_shaped (a 0-d object array
// holding None, optional); then the camera conversion weak_persp_to_blender
// writes: shift_x, shift_y (0-d float64), transl (3,) float64,
// focal_length_in_mm, focal_length_in_px (0-d float64), center (2,) float32,
// sensor_width (0-d int64, ExPose's integer default). Members are DEFLATED
// with ZIP64 extra fields in their local headers, as NumPy writes them (our
// zip writer also puts them in the central directory, where NumPy has none;
// readers take either).
//
// ExPose's camera, reproduced here: a perspective camera of focal length
// focal_length_in_px (5000 by default, not the real camera's) whose
// principal point is the bbox centre (`center`); joints + transl are the
// joints in that camera, and proj_joints are the weak-perspective
// projection s * (joints.xy + transl.xy), s = 2 f / (transl.z * bbox size),
// in crop coordinates ([-1, 1] across the square bbox). A true camera of
// focal F and principal point (W/2, H/2) sees the pelvis at depth
// Z = transl.z * F / f and at X = transl.x + (center.x - W/2) * transl.z / f
// (Y likewise), which is how metric roots are recovered.
//
// Vertices: no body model is available, so `vertices` is all zeros with
// ExPose's shape and dtype; deflated it costs 0.1 KB per file instead of
// 123 KB.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "synth/corruption.h"

namespace dsag::synth {

struct ExposeWriterOptions {
  double focal_length_px = 5000.0;  // ExPose demo's --focal-length default.
  int sensor_width_mm = 36;         // ExPose demo's sensor_width default.
  double bbox_scale = 1.2;          // ExPose's dset_scale_factor on the detector's box.
  // zlib level; np.savez_compressed uses 6, which gives the same layout 4%
  // smaller but deflates the zero vertices three times slower.
  int deflate_level = 1;
  bool write_v_shaped = true;  // The 0-d object array some ExPose runs save.
  std::string image_extension = ".jpg";

  std::string Check() const;
};

// "<video>_frame_<frame:06d><extension>".
std::string ExposeImageName(const std::string& video, int frame, const std::string& extension);

// The .npz bytes of one detection, with fname = `fname`.
std::vector<uint8_t> SerializeExposeParams(const SynthObservation& observation,
                                           const SynthDetection& detection,
                                           const std::string& fname,
                                           const ExposeWriterOptions& options);

struct ExposeWriteStats {
  int64_t files = 0;
  int64_t bytes = 0;
};

// Writes every detection of `observation` under `video_dir` (created if
// needed). Throws InputError when a folder or file cannot be written.
ExposeWriteStats WriteExposeVideo(const std::string& video_dir, const std::string& video,
                                  const SynthObservation& observation,
                                  const ExposeWriterOptions& options);

}  // namespace dsag::synth
