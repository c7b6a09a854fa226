// Person tracking and actor selection: the detections of a video (every
// person of every frame, in no particular order within a frame) become
// tracks, one per person, and the tracks of the performers become the
// sequence's actors.
//
// Tracking is frame by frame: each live track predicts its image-box centre
// and 3D root at the frame (constant velocity over its recent detections),
// every (track, detection) pair inside the gates gets a cost, and an optimal
// assignment (assignment.h) matches them; unmatched detections start tracks
// and a track unseen for more than max_gap_frames ends. Fragments of one
// person split by a longer gap are then stitched when their positions agree.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "prep/observation.h"

namespace dsag::prep {

struct TrackerOptions {
  // Gates; a pair outside any of them is never matched.
  // Image-centre distance to the prediction, in units of the track's box
  // height, one frame after the track was last seen...
  double max_center_distance = 0.6;
  // ...growing by this per further frame unseen.
  double center_distance_growth = 0.03;
  // Box heights differ at most by this factor (an outlier estimate with a
  // tilted body can shrink its box by a third).
  double max_size_ratio = 1.6;
  // 3D root (pelvis) distance to the prediction one frame after the track was
  // last seen, metres (monocular depth noise, a planted 0.3 m outlier jump)...
  double max_root_distance_m = 0.7;
  // ...growing by this per further frame unseen (about a brisk walk).
  double root_distance_growth_m = 0.04;

  // Cost of a pair: center_weight * centre distance (box heights) +
  // root_weight * root distance (metres).
  double center_weight = 1.0;
  double root_weight = 1.0;

  // Constant-velocity prediction: a least-squares line through the track's
  // last velocity_window detections, extrapolated at most
  // max_prediction_frames past the last one (a velocity from noisy depths
  // must not carry a track away over a long gap). Off: the last position.
  bool constant_velocity = true;
  int velocity_window = 10;
  int max_prediction_frames = 10;

  // A track unseen for more than this many frames ends (1 s at 30 fps).
  int max_gap_frames = 30;

  // More detections in one frame is not a video of people but a broken
  // file: the frame's cost matrix grows with its square, so it is refused.
  int max_detections_per_frame = 100;

  // Stitching: a track that ended and one that starts later (gap of at most
  // stitch_max_gap_frames) become one when the mean roots of the first's last
  // and the second's first stitch_window detections lie within
  // stitch_max_root_distance_m + stitch_root_distance_growth_m * gap and their
  // box heights within max_size_ratio. Closest pairs are joined first.
  bool stitch = true;
  int stitch_max_gap_frames = 300;
  int stitch_window = 5;
  double stitch_max_root_distance_m = 0.5;
  double stitch_root_distance_growth_m = 0.01;

  // SelectActors drops tracks seen in fewer frames (detector flicker, a
  // passer-by, an outlier estimate that started its own track).
  int min_track_frames = 15;

  // "" when sound, else the reason.
  std::string Check() const;
};

struct Track {
  // Indices into VideoObservations::detections, increasing frame (one per
  // frame).
  std::vector<int> detections;
  int first_frame = 0, last_frame = 0;  // Inclusive.
  int frames = 0;                       // Frames seen: detections.size().
  double mean_box_height = 0.0;         // Pixels, over the detections.
  double mean_center_x = 0.0;           // Box centre x, pixels, over the detections.
  std::array<double, 3> mean_root{};    // Metres, camera frame.
  int fragments = 1;                    // Pieces joined by stitching.
};

// The tracks of a video: every detection belongs to exactly one track.
// Ordered by first frame, then first detection index. Deterministic (no
// dependence on threads; ties go to the lower track and detection index).
// Throws UsageError for invalid options, InputError (naming the detection's
// source) for a negative frame, a non-finite root or box, a box height
// that is not positive, or a frame with more than max_detections_per_frame
// detections.
std::vector<Track> TrackDetections(const VideoObservations& video, const TrackerOptions& options);

// Which tracks are the sequence's actors.
//
// Rule: tracks seen in fewer than min_track_frames frames are dropped
// ("short_track"); the rest are ranked by the main-actor score, the sum over
// the frames seen of the squared box height (the image area a person covers
// over the video: the performers are present throughout and nearest the
// camera; a bystander further back has smaller boxes, and one present while
// an actor is missing must be seen four times as long at twice the
// distance to win), ties to the lower
// track index, and the top num_actors are the actors; others are dropped
// ("not_actor"). The actors are then ordered left to right in the image:
// by mean box centre x over the frames in which all of them are seen (over
// each one's own frames when there is no such frame), ties to the lower
// track index. So with two actors, actor 1 is the one further left in the
// image (the camera's left, the performers' right in a front view).
struct ActorSelection {
  std::vector<int> actors;   // Track indices, in actor order.
  std::vector<int> dropped;  // The other tracks, increasing index.
  // One per dropped track: "short_track: ..." or "not_actor: ...", with the
  // measured values.
  std::vector<std::string> dropped_reason;
};

// With fewer than num_actors tracks left, `actors` has fewer entries (the
// pipeline rejects the video). Throws UsageError for invalid options or
// num_actors < 1, InputError when a track names a detection outside `video`.
ActorSelection SelectActors(const std::vector<Track>& tracks, const VideoObservations& video,
                            int num_actors, const TrackerOptions& options);

}  // namespace dsag::prep
