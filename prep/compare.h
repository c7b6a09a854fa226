// `dsag compare`: a candidate dataset (e.g. prep's output) against a
// reference (e.g. the synth corpus's truth.h5), sequence by sequence.
//
// Sequences are matched by name. The candidate's frame u is the reference's
// frame u + filter_start_frame (prep trims frames before the first
// detection; 0 when the column is absent), over the frames both have. The
// candidate lives in another frame of axes (prep: the camera's), so per
// sequence one rigid motion (rotation + translation, Kabsch over every joint
// of every frame both observe) maps it onto the reference, for the actor
// pairing (identity or swapped, for two actors) that fits best. Then:
// - mpjpe_mm, body_mpjpe_mm, hand_mpjpe_mm: mean per-joint position error
//   after root alignment (refine/evaluation.h), millimetres;
// - accel_error_mm: mean |x[t+1] - 2x[t] + x[t-1]| error per joint-frame;
// - finger_off_axis_deg / axis_error_deg: the single-axis finger measures;
// - actor_assignment_accuracy: of the candidate's observed actor-frames, the
//   fraction whose root lies nearest to, and within
//   assignment_max_distance_m of, the reference actor it is paired with, and
//   whose root-aligned body pose is within assignment_max_pose_error_m (mean
//   per body joint) of that actor's: the same person, moving like it (the
//   rigid fit can put a wrong person's root where the actor's was);
// - actor_order_accuracy: of the two-actor sequences, the fraction whose best
//   pairing is the identity (the candidate's actor order is the reference's).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "refine/evaluation.h"

namespace dsag::prep {

struct CompareOptions {
  refine::EvaluationOptions evaluation;
  // A candidate actor farther than this from every reference actor (after
  // alignment) is a wrong person (e.g. a bystander tracked instead).
  double assignment_max_distance_m = 0.5;
  // A candidate actor whose body pose is farther than this (mean per body
  // joint, root-aligned) from its reference actor's is someone else. Raw
  // estimates with outliers stay well under it (the synth corpus: ~80 mm).
  double assignment_max_pose_error_m = 0.25;
  // "rigid" (one rotation + translation per sequence) or "none" (the two
  // files share their frame of axes).
  std::string align = "rigid";

  std::string Check() const;
};

struct SequenceComparison {
  std::string name;
  int64_t offset = 0;  // Reference frame of the candidate's frame 0.
  refine::MotionErrors errors;
  int64_t actor_frames = 0;
  int64_t assigned_frames = 0;  // Of those, correctly assigned.
  bool swapped = false;         // Best pairing swaps the two actors.
  double alignment_rms_mm = 0;  // Residual of the rigid fit.
};

struct CompareReport {
  int64_t reference_sequences = 0;
  int64_t candidate_sequences = 0;
  int64_t matched = 0;
  int64_t missing = 0;          // In the reference, not in the candidate.
  int64_t extra = 0;            // In the candidate, not in the reference.
  refine::MotionErrors errors;  // Means over the matched sequences' actors.
  int64_t actor_frames = 0;
  int64_t assigned_frames = 0;
  double actor_assignment_accuracy = 0;
  int64_t two_actor_sequences = 0;
  double actor_order_accuracy = 0;
  std::vector<SequenceComparison> sequences;  // Matched, in the candidate's order.
  std::vector<std::string> missing_names;
};

// Throws InputError for unreadable files or different skeletons, UsageError
// for bad options.
CompareReport CompareDatasets(const std::string& reference, const std::string& candidate,
                              const CompareOptions& options = {});

}  // namespace dsag::prep
