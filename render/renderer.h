// Draws skeleton motion with OpenCV: bones coloured by chain (left, right,
// spine; each finger its own colour), joints, a ground grid, the root
// trajectory, several actors, a title and frame counter, and a magnified inset
// of each hand (the paper's Fig. 1 dotted boxes). Deterministic: the same
// input gives the same pixels.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/sequence.h"
#include "core/skeleton.h"
#include "render/camera.h"

namespace dsag::render {

struct RenderOptions {
  int width = 640;
  int height = 480;
  CameraOptions camera;
  bool grid = true;           // Ground grid under the lowest joint of the sequence.
  bool trajectory = true;     // Trace of each actor's root on the ground so far.
  bool finger_insets = true;  // Magnified hands (skeletons with fingers only).
  bool joints = true;         // A dot per joint.
  bool frame_counter = true;  // "t / T" in the top-right corner.
  bool antialias = true;      // cv::LINE_AA; off is ~2x faster.
  int bone_thickness = 2;     // Pixels.
  int joint_radius = 3;       // Pixels.
  bool Check(std::string* error) const;
};

class Canvas;

// Renders one sequence (any topology; joints from Sequence::actors[p].joints).
// The camera is fitted once to the whole sequence so the view does not jump.
class SequenceRenderer {
 public:
  SequenceRenderer(const core::Skeleton& skeleton, const core::Sequence& sequence,
                   const RenderOptions& options, std::string title);

  int num_frames() const { return sequence_.num_frames; }
  const Camera& camera() const { return camera_; }

  // Draws frame t into `image` (reallocated to height x width, CV_8UC3).
  void RenderFrame(int t, cv::Mat* image) const;
  // Draws frame t on any canvas (raster or SVG; renderer.cc).
  void Draw(int t, Canvas& canvas) const;
  // The frames a contact sheet of `count` shows: evenly spaced, first and last included.
  std::vector<int> SheetFrames(int count) const;
  const RenderOptions& options() const { return options_; }

  // `count` evenly spaced frames (first and last included) tiled in rows of
  // `columns` images, each scaled to `tile_width` pixels wide.
  cv::Mat ContactSheet(int count, int columns, int tile_width = 320) const;

 private:
  void DrawGrid(Canvas& canvas) const;
  void DrawActor(int actor, int t, Canvas& canvas) const;
  void DrawHandInsets(int t, Canvas& canvas) const;
  void DrawLegend(Canvas& canvas) const;

  const core::Skeleton& skeleton_;
  const core::Sequence& sequence_;
  RenderOptions options_;
  std::string title_;
  Camera camera_;
  double ground_ = 0;                        // Height of the ground plane along the up axis.
  std::vector<cv::Scalar> bone_colors_;      // Per child joint.
  std::vector<int> left_hand_, right_hand_;  // Wrist first, then finger joints.
};

// The contact sheets of `renderers` side by side as one SVG document
// (vector: lines, circles and text, for paper figures); tiles at each
// renderer's frame size, the frames ContactSheet would show.
std::string SvgSheet(const std::vector<const SequenceRenderer*>& renderers, int count, int columns);

// Horizontally joins images of the same height (e.g. real | generated).
cv::Mat SideBySide(const std::vector<cv::Mat>& images);

// Writes frames [0, num_frames) of each renderer side by side as an MP4 to
// `path`, atomically (temp + rename): H.264 (fourcc avc1) where OpenCV's
// FFmpeg backend has an encoder, else MPEG-4 Part 2 (mp4v) with a warning.
// Returns the codec written ("h264" or "mpeg4"). Renderers with fewer frames
// hold their last frame. Throws InputError if no encoder can be opened.
std::string WriteVideo(const std::string& path,
                       const std::vector<const SequenceRenderer*>& renderers, double fps);

// Writes an image (PNG/JPEG by extension) atomically; throws InputError on failure.
void WriteImage(const std::string& path, const cv::Mat& image);

}  // namespace dsag::render
