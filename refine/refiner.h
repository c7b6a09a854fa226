// Refinement of actor tracks (PROTOCOL.md §4): the Ceres objective of
// cost_functions.h, solved per track, plus drivers over sequences and
// datasets that store a summary per track in the sequence's refine_*
// columns.
//
// How a track is solved, and why that way (speed: >= 2,000 frames/s per core
// for a 100-frame 52-joint track):
// - Frames are grouped into segments across gaps of at most max_gap_frames;
//   missing frames inside a segment are filled by the smoothness terms, and
//   longer gaps split the track (each segment is an independent problem).
// - Body stage: root translation and the rotations of every non-finger joint,
//   each rotation a chart around its estimate (so the start is the estimate
//   itself, the data term is exactly linear there, and Levenberg-Marquardt
//   stops after 3-4 iterations). Every residual is a small block with
//   analytic derivatives: one rotation, or one joint over two or three
//   frames; the normal equations are block-banded in time and
//   SPARSE_NORMAL_CHOLESKY (Eigen's, no helper threads) factors them in time
//   linear in the length. The optional FK position terms (options.h: off by
//   default, as estimator joints are FK of the same rotations) couple each
//   joint's whole chain and cost 3-4 times as much.
// - Finger stage: given the observed wrist frames, fingers are independent of
//   the body and of each other, so they form a second, small problem: per
//   finger joint one axis (SphereManifold<3>, started from the principal
//   direction of the observed rotations, held across its bone by a hinge
//   prior) and one bounded angle per frame.
// - Ceres runs single-threaded per track and tracks run in parallel (TBB),
//   which keeps results identical whatever the thread count.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/logging.h"
#include "core/sequence.h"
#include "core/skeleton.h"
#include "refine/options.h"

namespace dsag::refine {

// Stored as a number in the refine_*status columns.
enum class RefineStatus {
  kOk = 0,            // Refined (solver converged, or a baseline ran).
  kNotConverged = 1,  // Iteration limit reached; the refined result is used.
  kFailed = 2,        // Solver failure or unusable result; the motion is unrefined.
  kTooShort = 3,      // No segment of two or more frames: nothing to smooth.
  kEmpty = 4,         // No frame, or no usable frame at all.
  kUnrefined = 5,     // method "none".
};
const char* StatusName(RefineStatus status);

struct RefineSummary {
  RefineStatus status = RefineStatus::kEmpty;
  int64_t num_frames = 0;       // T of the track.
  int64_t observed_frames = 0;  // Valid with finite, well-formed values.
  int64_t unusable_frames = 0;  // Marked valid but not finite or degenerate.
  int64_t filled_frames = 0;    // Missing frames inside segments, now valid.
  int segments = 0;
  // Sums over stages (body, fingers) and segments, in Ceres' units
  // (half the sum of squared, robustified residuals).
  double initial_cost = 0;
  double final_cost = 0;
  int iterations = 0;
  // Worst over the solves: "convergence", "no_convergence", "failure", or ""
  // when nothing was solved.
  std::string termination;
  double time_s = 0;
  // Mean geodesic distance (degrees) of the finger rotations to their best
  // single-axis fit, before and after; NaN without fingers.
  double off_axis_raw_deg = std::numeric_limits<double>::quiet_NaN();
  double off_axis_deg = std::numeric_limits<double>::quiet_NaN();
  std::string message;  // Readable detail for failures.
};

// Refines one actor in place with options.method. T = motion->valid.size();
// `fps` scales the temporal differences (options.h). The output is always
// finite and consistent (joints = FK of the rotations); frames outside every
// segment keep valid = 0. A failed solve leaves the motion unrefined (but
// finite) and says so in the summary. Throws InputError for arrays whose
// sizes do not fit the skeleton or a skeleton that FK cannot walk (ntu25),
// UsageError for invalid options.
RefineSummary RefineActor(const core::Skeleton& skeleton, core::ActorMotion* motion,
                          const RefineOptions& options, double fps = 30.0);

struct SequenceSummary {
  std::vector<RefineSummary> actors;
  RefineStatus status = RefineStatus::kOk;  // Worst over the actors.
  bool rejected = false;                    // on_failure = reject and the solve failed.
  std::string reject_detail;
};

// Refines every actor of a sequence and writes its columns:
// refine_method (0 none, 1 ceres, 2 savgol, 3 one-euro), refine_status,
// and per actor p refine_p<p>_status, _initial_cost, _final_cost,
// _iterations, _termination (0 convergence, 1 no_convergence, 2 failure,
// -1 not solved), _off_axis_raw_deg, _off_axis_deg, _filled_frames,
// _unusable_frames, _segments; with options.record_times also refine_time_s
// and refine_p<p>_time_s (wall times, so outputs then differ run to run). A failed actor under
// on_failure = "reject" marks the sequence rejected (the caller removes it).
SequenceSummary RefineSequence(const core::Skeleton& skeleton, core::Sequence* sequence,
                               const RefineOptions& options);

struct DatasetRefineReport {
  int64_t sequences = 0;
  int64_t frames = 0;  // Actor frames processed.
  int64_t ok = 0;
  int64_t not_converged = 0;
  int64_t failed = 0;     // Kept unrefined.
  int64_t too_short = 0;  // Including empty tracks.
  int64_t rejected = 0;   // Moved to dataset->rejects.
  double time_s = 0;      // Wall time.
};

// Refines every sequence, options.threads at a time (each sequence on one
// thread, so the result does not depend on the count). Rejected sequences
// move, in order, to dataset->rejects with reason "refine_failed". The
// effective options go into provenance.config_yaml by the caller.
DatasetRefineReport RefineDataset(core::Dataset* dataset, const RefineOptions& options,
                                  core::ProgressBar* progress = nullptr);

}  // namespace dsag::refine
