// NTU RGB+D's own Kinect v2 `.skeleton` text files (PROTOCOL.md §7), the raw
// format every skeleton action-recognition repository reads, and the usual
// rule choosing which tracked bodies are the actors.
//
// File layout (one value group per line, whitespace-separated, LF or CRLF):
//   frame count
//   per frame: body count, then per body
//     bodyID clippedEdges handLeftConfidence handLeftState
//       handRightConfidence handRightState isRestricted leanX leanY
//       trackingState                                   (10 values)
//     joint count (25)
//     25 lines: x y z depthX depthY colorX colorY
//               orientationW orientationX orientationY orientationZ
//               trackingState                           (12 values)
// x y z are metres in the Kinect camera frame: +x to the sensor's left, +y
// up, +z out of the sensor towards the scene.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace dsag::prep {

inline constexpr int kKinectJoints = 25;
// Kinect v2 tracks at most six bodies; a file claiming more is not one.
inline constexpr int kKinectMaxBodies = 6;
// Largest file ReadKinectSkeleton reads (real ones are under 1 MB).
inline constexpr uint64_t kKinectMaxFileBytes = uint64_t{256} << 20;

struct KinectBody {
  std::string body_id;  // A 64-bit tracking id, kept as written.
  int tracking_state = 0;
  std::array<float, kKinectJoints * 3> xyz{};  // Camera-space positions, metres.
};

struct KinectFrame {
  std::vector<KinectBody> bodies;
};

struct KinectSkeletonFile {
  std::vector<KinectFrame> frames;  // As many as the first line says.
};

// Parses a whole file. Throws core::InputError naming `source`, the line and
// what was expected (a count that does not fit the text left, a line with too
// few values, a non-number, more than kKinectMaxBodies bodies, a joint count
// other than 25, a non-finite coordinate, text after the last frame).
KinectSkeletonFile ParseKinectSkeleton(const std::string& text, const std::string& source);
KinectSkeletonFile ReadKinectSkeleton(const std::string& path);

struct BodySelectionOptions {
  // Bodies tracked in fewer frames are noise (CTR-GCN's
  // get_raw_denoised_data.py, noise_len_thres = 11), unless no body is longer.
  int min_body_frames = 11;
};

// One chosen body: its frames (indices into the file's frames) and positions.
struct SelectedBody {
  std::string body_id;
  double motion = 0;               // The ranking value (see SelectBodies).
  std::vector<int> frames;         // Increasing file frame indices.
  std::vector<float> xyz;          // frames.size() * 25 * 3, camera space.
};

struct BodySelection {
  std::vector<SelectedBody> bodies;  // Ranked by motion, most first; at most `count`.
  int tracked_bodies = 0;            // Distinct body ids in the file.
  int short_bodies = 0;              // Dropped as shorter than min_body_frames.
};

// The usual rule (ST-GCN / 2s-AGCN ntu_gendata.py, CTR-GCN's denoising by
// length): group detections by body id, drop bodies tracked in fewer than
// min_body_frames frames (unless that would drop all: then the longest stays),
// rank the rest by motion = std(x) + std(y) + std(z) over all of the body's
// joints and frames, and keep the `count` first (ties: the earlier first
// appearance). Deterministic.
BodySelection SelectBodies(const KinectSkeletonFile& file, int count,
                           const BodySelectionOptions& options = {});

}  // namespace dsag::prep
