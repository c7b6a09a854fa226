// Options of the refinement (PROTOCOL.md §4) and of the baseline smoothers,
// loaded from configs/refine.yaml through formats::ConfigBinder.
//
// Units: weights multiply residuals, so a weight is one over the deviation
// that costs as much as one unit of squared residual: rotation terms are in
// radians, position terms in metres. Temporal differences are taken per frame
// and rescaled to `reference_fps` (velocities by fps / reference_fps,
// accelerations by its square), so one configuration fits any frame rate.
#pragma once

#include <string>

namespace dsag::formats {
class ConfigBinder;
}

namespace dsag::refine {

struct RefineOptions {
  // "ceres" (the objective below), "savgol", "one-euro" (baselines) or "none"
  // (copy, only the summary is written).
  std::string method = "ceres";

  // --- Body data terms (joints outside the finger chains, and the root).
  // One over the typical error of an estimated local rotation (~3 degrees).
  double rotation_weight = 20.0;
  // FK joint positions against the estimator's joints. Off by default:
  // estimators report joints that are FK of their own rotations, so the term
  // adds no information, only a reweighting (measured on the synthetic
  // corpus: mpjpe -1% at weight 5, +6% at 20), while coupling every joint's
  // chain makes the solve 3-4 times slower. 50 (2 cm) suits joints that are
  // measured independently of the rotations.
  double position_weight = 0.0;
  // "cauchy", "huber", "soft_l1" or "none", on every data term: per-frame
  // estimators flip and twist, and those frames must not pull the track.
  std::string loss = "cauchy";
  // Residual, in radians, where the robust loss of rotation terms bends (about
  // 3 noise deviations).
  double rotation_loss_scale = 0.15;
  // Same for position terms, in metres.
  double position_loss_scale = 0.06;

  // --- Body temporal smoothness.
  // Local rotations: first and second differences in the tangent space.
  double rotation_velocity_weight = 0.0;
  double rotation_acceleration_weight = 100.0;
  // Root translation, metres.
  double root_velocity_weight = 0.0;
  double root_acceleration_weight = 300.0;
  // FK joint positions, metres; each term couples the whole chain of a joint
  // over three frames, which makes the normal equations much denser, so they
  // are off unless asked for.
  double position_velocity_weight = 0.0;
  double position_acceleration_weight = 0.0;

  // --- Fingers.
  // "single_axis": per finger joint one unit axis per track and one angle per
  // frame (the paper's constraint); "free": finger joints are refined like
  // body joints; "keep": finger rotations are copied.
  std::string fingers = "single_axis";
  // One over the typical error of an estimated finger rotation (~6 degrees).
  double finger_rotation_weight = 10.0;
  // Finger joint positions in the wrist frame, metres (finger bones are short,
  // so this mostly orders the proximal joints).
  double finger_position_weight = 100.0;
  double finger_velocity_weight = 0.0;
  double finger_acceleration_weight = 50.0;
  // Hard bounds of every finger angle, radians, with the axis oriented so
  // that the mean angle is positive (flexion).
  double finger_angle_min = -1.2;
  double finger_angle_max = 2.4;
  // Soft range: angles beyond it pay finger_prior_weight per radian.
  double finger_prior_min = -0.6;
  double finger_prior_max = 1.9;
  double finger_prior_weight = 10.0;
  // Hinge prior: the axis component along the joint's bone (the child's rest
  // offset; the distal joint continues its own bone) pays this much per unit.
  // Estimators twist fingers about their bones; without the prior a slowly
  // varying twist tilts the fitted axis towards the bone.
  double finger_axis_bone_weight = 30.0;

  // --- Gaps and bad input.
  // Interior runs of missing frames up to this length are filled by the
  // smoothness terms; a longer run splits the track into separately solved
  // segments and stays marked invalid.
  int max_gap_frames = 30;
  // A valid frame whose rotation is this far (degrees) from the midpoint of
  // its two neighbours, which agree with each other, starts the solve from
  // that midpoint instead (a flip would otherwise need a 180-degree step).
  double outlier_init_deg = 60.0;
  // Difference scaling reference (see the header comment).
  double reference_fps = 30.0;
  // What happens to a sequence whose solve failed: "keep" stores the
  // unrefined motion with refine_status = failed, "reject" moves it to the
  // dataset's rejects.
  std::string on_failure = "keep";
  // Whether a solve that hit the iteration limit counts as refined (true) or
  // as a failure (false).
  bool accept_not_converged = true;

  // --- Solver.
  // "sparse_normal_cholesky", "dense_normal_cholesky", "dense_qr" or "cgnr"
  // (with FK position terms: preconditioned by the per-joint terms).
  std::string linear_solver = "sparse_normal_cholesky";
  // "eigen_sparse" or "suite_sparse" for the sparse solvers. Eigen's is as
  // fast on these banded systems and starts no threads of its own, so tracks
  // solved in parallel do not oversubscribe the cores.
  std::string sparse_library = "eigen_sparse";
  // Levenberg-Marquardt iterations per stage; the start (the estimates) is
  // close, so few are needed.
  int max_iterations = 15;
  double function_tolerance = 1e-3;
  double gradient_tolerance = 1e-8;
  double parameter_tolerance = 1e-6;
  // "analytic" (fast) or "autodiff": the rotation and finger terms through
  // ceres::AutoDiffCostFunction on the same residuals, to cross-check.
  std::string derivatives = "analytic";
  // Threads of one Ceres solve; tracks run in parallel instead (threads).
  int solver_threads = 1;
  // Tracks refined in parallel; 0 uses every core.
  int threads = 0;
  // Store solve times in the refine_*time_s columns. Off: times differ from
  // run to run, and outputs must be the same bytes for the same input.
  bool record_times = false;

  // --- Baselines (comparison only).
  int savgol_window = 7;  // Odd.
  int savgol_order = 2;
  double one_euro_min_cutoff_hz = 1.0;
  double one_euro_beta = 0.5;
  double one_euro_d_cutoff_hz = 1.0;

  // "" when the options are usable, else the reason.
  std::string Check() const;
  // Binds every field under its YAML key (e.g. "solver.max_iterations").
  void Bind(formats::ConfigBinder* binder);
};

// Loads a YAML file over the defaults; throws InputError for an unknown key
// or a bad value and UsageError when the result fails Check().
RefineOptions LoadRefineOptions(const std::string& path);

}  // namespace dsag::refine
