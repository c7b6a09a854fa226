// What an estimator adapter (expose_reader.h, vibe_reader.h) reports for one
// video, before tracking: every person detection of every frame, converted
// to one common form.
//
// Frames of axes: the real camera's (OpenCV: x right, y down, z along the
// optical axis), metres. Rotations are smplh52 local rotations (the root's,
// global orient, in camera axes), row-major 3x3, column-vector convention
// (core/rotation.h).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace dsag::prep {

// The real camera that filmed the video (not the estimator's own crop
// camera): pinhole, principal point at the image centre.
struct CameraIntrinsics {
  double focal_px = 1050.0;  // Kinect v2 colour camera, 1920 x 1080 (NTU RGB+D).
  int image_width = 1920;
  int image_height = 1080;

  std::string Check() const;
};

// One person in one frame.
struct Detection {
  int frame = 0;  // 0-based frame index within the video.
  // Image-space box of the person in the real camera: centre x, centre y,
  // width, height, pixels.
  std::array<double, 4> box{};
  std::vector<double> rotations;  // 52*9 local rotations (smplh52).
  // 52*3 joint positions in camera axes relative to the root joint (pelvis),
  // as the estimator reports them; empty when it reports none for smplh52's
  // joints (VIBE).
  std::vector<double> joints;
  std::array<double, 3> root{};  // Pelvis position in the real camera, metres.
  // False when the estimator has no hands (VIBE): finger rotations are then
  // the identity (the rest pose).
  bool has_fingers = true;
  std::array<double, 10> betas{};  // The estimator's shape coefficients.
  // Standing height estimated from the estimator's joints, metres; NaN when
  // unknown. Used for the template rest pose when no joints are given.
  double height_m = std::numeric_limits<double>::quiet_NaN();
  int source_track = -1;  // The estimator's own track id (VIBE), -1 when none.
  std::string source;     // File the detection came from, for messages.
};

// A file or record of a video that could not be used. The pipeline stores
// each in /rejects ("<video>/<item>", reason, detail).
struct ObservationProblem {
  std::string item;    // File name within the video folder, or e.g. "track 3".
  std::string reason;  // Machine-readable word: "bad_file", "missing_key", "bad_shape",
                       // "bad_rotation", "duplicate_frame", ...
  std::string detail;  // Readable: file, field, expected versus found.
};

struct VideoObservations {
  std::string video;   // Video name (its folder name).
  std::string source;  // Folder or file read.
  int num_frames = 0;  // 1 + the largest frame index with a detection.
  // Sorted by frame; within a frame in reading order (ExPose: detection
  // index; VIBE: track id).
  std::vector<Detection> detections;
  std::vector<ObservationProblem> problems;
  int64_t files = 0;  // Estimator files read (including the ones in problems).
};

}  // namespace dsag::prep
