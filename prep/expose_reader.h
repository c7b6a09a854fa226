// Reads ExPose's per-detection `*_params.npz` files (PROTOCOL.md §2;
// synth/expose_writer.h documents the layout and the camera) into the common
// Detection form of prep/observation.h.
//
// Rotations: full_pose (55,3,3) rows [0..21, 25..54] (the jaw and eyes are
// dropped); without full_pose, global_orient + body_pose + left_hand_pose +
// right_hand_pose. Every rotation must be finite and orthonormal within
// ExposeReadOptions::orthonormal_tolerance with det > 0; within it, it is
// projected onto SO(3) (float32 files are never exactly orthonormal).
//
// Joints: `joints` rows [0..21, 25..54], relative to row 0 (the pelvis).
//
// Camera: ExPose's own camera has focal f = focal_length_in_px and its
// principal point at the bbox centre `center`; the pelvis there is
// p = joints[0] + transl. The real camera (focal F, principal point at the
// image centre, W x H) sees it at Z = p.z F / f, X = p.x + (center.x - W/2)
// p.z / f, Y = p.y + (center.y - H/2) p.z / f. The box is the bounding box of
// the 52 joints (root + relative joints) projected by the real camera.
//
// Every array may carry a leading batch axis of length 1 (ExPose before
// squeezing); it is dropped.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "prep/observation.h"

namespace dsag::prep {

struct ExposeReadOptions {
  CameraIntrinsics camera;  // The real camera (NTU's Kinect v2 colour camera by default).
  // Number in the image name of the video's first frame (NTU frame dumps
  // often start at 1): frame index = number in the name - first_frame_number.
  int first_frame_number = 0;
  // Largest frame index accepted (a bound on what consumers allocate per
  // frame; NTU videos have at most 300 frames): beyond it the name counts as
  // bad_frame_name.
  int max_frame_index = 10000000;
  // Largest |R^T R - I| (entry-wise) accepted for a rotation; float32
  // rotations are off by ~1e-7, a corrupted one by far more.
  double orthonormal_tolerance = 1e-2;

  std::string Check() const;  // "" when sound, else the reason.
};

// One `*_params.npz` file. The detection's frame is 0 (the file does not
// know it; ReadExposeVideo sets it from the image name). Throws
// core::InputError naming `source`, the key and expected versus found for a
// corrupt archive, a missing key, a wrong shape or dtype, a non-finite value,
// a non-positive depth or a rotation that is not one; core::UsageError for
// invalid options.
Detection ParseExposeParams(const uint8_t* bytes, size_t size, const std::string& source,
                            const ExposeReadOptions& options);

// Every detection of one video: the `*_params.npz` files directly in
// `video_dir` and one folder down (ExPose's <image>_<idx:03d>/ folders),
// grouped by image name (<image> = the file name less `_<idx>_params.npz`),
// frame = the last run of digits in the image name's stem (its extension
// removed) minus first_frame_number. Detections are sorted by (frame,
// detection idx). A file that cannot be used becomes an ObservationProblem
// (item: its path relative to video_dir; reason bad_file, missing_key,
// bad_shape, bad_value, bad_rotation; detail: the error text) and the others
// are read; so do a name without digits or a negative frame index
// ("bad_frame_name") and a second image name for a frame already seen
// ("duplicate_frame", every file of that image left out). Throws
// core::InputError when the folder cannot be read or holds no
// `*_params.npz` at all. Files are parsed in parallel; the result does not
// depend on the thread count.
VideoObservations ReadExposeVideo(const std::string& video_dir, const std::string& video_name,
                                  const ExposeReadOptions& options);

}  // namespace dsag::prep
