# dsag refine: the refinement of PROTOCOL.md §4 (refine/options.h has every
# key with its reason). These values are the built-in defaults; the test
# RefineOptionsTest.ShippedConfigEqualsDefaults keeps the two in step.
#
# Weights multiply residuals: one over the deviation that costs one unit.
# Rotations in radians, positions in metres; temporal differences per frame at
# reference_fps (other frame rates are rescaled).

# ceres | savgol | one-euro | none
method: ceres

data:
  rotation_weight: 20.0        # 1 / (3 degrees): per-frame estimator jitter.
  # FK joint positions against the estimator's joints. 0: estimator joints are
  # FK of its own rotations, so the term only reweights (no accuracy gain on
  # the synthetic corpus) at 3-4x the solve time. 50 (2 cm) for joints
  # measured independently of the rotations.
  position_weight: 0.0
  loss: cauchy                 # cauchy | huber | soft_l1 | none
  rotation_loss_scale: 0.15    # radians, where the robust loss bends.
  position_loss_scale: 0.06    # metres.

smoothness:
  rotation_velocity_weight: 0.0
  # 100 with rotation_weight 20: a cut-off near 2 Hz at 30 fps, above the
  # frequencies of human motion that matter and below estimator jitter.
  rotation_acceleration_weight: 100.0
  root_velocity_weight: 0.0
  root_acceleration_weight: 300.0
  position_velocity_weight: 0.0       # FK positions; each term couples a chain
  position_acceleration_weight: 0.0   # over three frames (slow), so off.

fingers:
  mode: single_axis            # single_axis | free | keep
  rotation_weight: 10.0        # 1 / (6 degrees).
  position_weight: 100.0       # Finger joints in the wrist frame.
  velocity_weight: 0.0
  acceleration_weight: 50.0
  angle_min: -1.2              # Hard bounds of each angle, radians, with the
  angle_max: 2.4               # axis oriented so that flexion is positive.
  prior_min: -0.6              # Soft range; beyond it each radian costs
  prior_max: 1.9               # prior_weight.
  prior_weight: 10.0
  # Axis component along the bone, per unit: estimators twist fingers about
  # their bones, and a slow twist would otherwise tilt the fitted hinge.
  axis_bone_weight: 30.0

gaps:
  max_gap_frames: 30           # Longer interior gaps split the track.
  outlier_init_deg: 60.0       # Isolated flips start from their neighbours.

reference_fps: 30.0
on_failure: keep               # keep (flagged in refine_status) | reject
accept_not_converged: true     # Iteration limit reached still counts as refined.

solver:
  linear_solver: sparse_normal_cholesky  # | dense_normal_cholesky | dense_qr | cgnr
  sparse_library: eigen_sparse           # | suite_sparse
  max_iterations: 15
  function_tolerance: 0.001
  gradient_tolerance: 1.0e-8
  parameter_tolerance: 1.0e-6
  derivatives: analytic        # | autodiff (same residuals, to cross-check)
  threads: 1                   # Threads of one solve; tracks run in parallel.

threads: 0                     # Tracks in parallel; 0 = every core.
record_times: false            # Solve times in refine_*time_s (outputs then differ run to run).

baselines:
  savgol_window: 7
  savgol_order: 2
  one_euro_min_cutoff_hz: 1.0
  one_euro_beta: 0.5
  one_euro_d_cutoff_hz: 1.0
