#include "refine/options.h"

#include <cmath>

#include "core/error.h"
#include "formats/config.h"

namespace dsag::refine {
namespace {

bool OneOf(const std::string& value, std::initializer_list<const char*> choices) {
  for (const char* c : choices)
    if (value == c) return true;
  return false;
}

bool NonNegative(double v) { return std::isfinite(v) && v >= 0; }

}  // namespace

std::string RefineOptions::Check() const {
  if (!OneOf(method, {"ceres", "savgol", "one-euro", "none"}))
    return "method must be ceres, savgol, one-euro or none, found '" + method + "'";
  if (!OneOf(loss, {"cauchy", "huber", "soft_l1", "none"}))
    return "loss must be cauchy, huber, soft_l1 or none, found '" + loss + "'";
  if (!OneOf(fingers, {"single_axis", "free", "keep"}))
    return "fingers must be single_axis, free or keep, found '" + fingers + "'";
  if (!OneOf(on_failure, {"keep", "reject"}))
    return "on_failure must be keep or reject, found '" + on_failure + "'";
  if (!OneOf(sparse_library, {"eigen_sparse", "suite_sparse"}))
    return "sparse_library must be eigen_sparse or suite_sparse, found '" + sparse_library + "'";
  if (!OneOf(derivatives, {"analytic", "autodiff"}))
    return "derivatives must be analytic or autodiff, found '" + derivatives + "'";
  if (!OneOf(linear_solver,
             {"sparse_normal_cholesky", "dense_normal_cholesky", "dense_qr", "cgnr"}))
    return "linear_solver must be sparse_normal_cholesky, dense_normal_cholesky, dense_qr or "
           "cgnr, found '" +
           linear_solver + "'";
  const std::pair<const char*, double> weights[] = {
      {"rotation_weight", rotation_weight},
      {"position_weight", position_weight},
      {"rotation_velocity_weight", rotation_velocity_weight},
      {"rotation_acceleration_weight", rotation_acceleration_weight},
      {"root_velocity_weight", root_velocity_weight},
      {"root_acceleration_weight", root_acceleration_weight},
      {"position_velocity_weight", position_velocity_weight},
      {"position_acceleration_weight", position_acceleration_weight},
      {"finger_rotation_weight", finger_rotation_weight},
      {"finger_position_weight", finger_position_weight},
      {"finger_velocity_weight", finger_velocity_weight},
      {"finger_acceleration_weight", finger_acceleration_weight},
      {"finger_prior_weight", finger_prior_weight},
      {"finger_axis_bone_weight", finger_axis_bone_weight},
      {"function_tolerance", function_tolerance},
      {"gradient_tolerance", gradient_tolerance},
      {"parameter_tolerance", parameter_tolerance},
  };
  for (const auto& [name, value] : weights)
    if (!NonNegative(value))
      return std::string(name) + " must be finite and >= 0, found " + std::to_string(value);
  if (!(rotation_loss_scale > 0) || !std::isfinite(rotation_loss_scale))
    return "rotation_loss_scale must be > 0";
  if (!(position_loss_scale > 0) || !std::isfinite(position_loss_scale))
    return "position_loss_scale must be > 0";
  if (!(rotation_weight > 0))
    return "rotation_weight must be > 0 (without it the rotations are unconstrained)";
  if (!(finger_rotation_weight > 0))
    return "finger_rotation_weight must be > 0 (without it the finger angles are unconstrained)";
  if (!(finger_angle_min < finger_angle_max))
    return "finger_angle_min must be below finger_angle_max";
  if (!(finger_prior_min <= finger_prior_max))
    return "finger_prior_min must be <= finger_prior_max";
  if (!(std::isfinite(finger_angle_min) && std::isfinite(finger_angle_max) &&
        std::isfinite(finger_prior_min) && std::isfinite(finger_prior_max)))
    return "finger angle bounds must be finite";
  if (max_gap_frames < 0) return "max_gap_frames must be >= 0";
  if (!(outlier_init_deg > 0)) return "outlier_init_deg must be > 0";
  if (!(reference_fps > 0) || !std::isfinite(reference_fps)) return "reference_fps must be > 0";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (solver_threads < 1) return "solver_threads must be >= 1";
  if (threads < 0) return "threads must be >= 0";
  if (savgol_window < 3 || savgol_window % 2 == 0)
    return "savgol_window must be odd and >= 3, found " + std::to_string(savgol_window);
  if (savgol_order < 0 || savgol_order >= savgol_window)
    return "savgol_order must be in [0, savgol_window)";
  if (!(one_euro_min_cutoff_hz > 0) || !(one_euro_d_cutoff_hz > 0) || !(one_euro_beta >= 0))
    return "one_euro cutoffs must be > 0 and beta >= 0";
  return "";
}

void RefineOptions::Bind(formats::ConfigBinder* b) {
  b->Bind("method", &method, "ceres | savgol | one-euro | none");
  b->Bind("data.rotation_weight", &rotation_weight, "per radian of rotation error");
  b->Bind("data.position_weight", &position_weight, "per metre of FK joint position error");
  b->Bind("data.loss", &loss, "cauchy | huber | soft_l1 | none");
  b->Bind("data.rotation_loss_scale", &rotation_loss_scale, "radians");
  b->Bind("data.position_loss_scale", &position_loss_scale, "metres");
  b->Bind("smoothness.rotation_velocity_weight", &rotation_velocity_weight, "per rad/frame");
  b->Bind("smoothness.rotation_acceleration_weight", &rotation_acceleration_weight,
          "per rad/frame^2");
  b->Bind("smoothness.root_velocity_weight", &root_velocity_weight, "per m/frame");
  b->Bind("smoothness.root_acceleration_weight", &root_acceleration_weight, "per m/frame^2");
  b->Bind("smoothness.position_velocity_weight", &position_velocity_weight, "per m/frame");
  b->Bind("smoothness.position_acceleration_weight", &position_acceleration_weight,
          "per m/frame^2");
  b->Bind("fingers.mode", &fingers, "single_axis | free | keep");
  b->Bind("fingers.rotation_weight", &finger_rotation_weight, "per radian");
  b->Bind("fingers.position_weight", &finger_position_weight, "per metre, wrist frame");
  b->Bind("fingers.velocity_weight", &finger_velocity_weight, "per rad/frame of angle");
  b->Bind("fingers.acceleration_weight", &finger_acceleration_weight, "per rad/frame^2");
  b->Bind("fingers.angle_min", &finger_angle_min, "hard bound, radians");
  b->Bind("fingers.angle_max", &finger_angle_max, "hard bound, radians");
  b->Bind("fingers.prior_min", &finger_prior_min, "soft range, radians");
  b->Bind("fingers.prior_max", &finger_prior_max, "soft range, radians");
  b->Bind("fingers.prior_weight", &finger_prior_weight, "per radian outside the soft range");
  b->Bind("fingers.axis_bone_weight", &finger_axis_bone_weight, "per unit of axis along the bone");
  b->Bind("gaps.max_gap_frames", &max_gap_frames, "longest interior gap that is filled");
  b->Bind("gaps.outlier_init_deg", &outlier_init_deg, "re-initialise isolated outliers");
  b->Bind("reference_fps", &reference_fps, "frame rate the smoothness weights refer to");
  b->Bind("on_failure", &on_failure, "keep | reject");
  b->Bind("accept_not_converged", &accept_not_converged, "iteration limit counts as refined");
  b->Bind("solver.linear_solver", &linear_solver,
          "sparse_normal_cholesky | dense_normal_cholesky | dense_qr | cgnr");
  b->Bind("solver.sparse_library", &sparse_library, "eigen_sparse | suite_sparse");
  b->Bind("solver.max_iterations", &max_iterations, "per stage");
  b->Bind("solver.function_tolerance", &function_tolerance);
  b->Bind("solver.gradient_tolerance", &gradient_tolerance);
  b->Bind("solver.parameter_tolerance", &parameter_tolerance);
  b->Bind("solver.derivatives", &derivatives, "analytic | autodiff");
  b->Bind("solver.threads", &solver_threads, "threads of one solve");
  b->Bind("threads", &threads, "tracks in parallel; 0 = all cores");
  b->Bind("record_times", &record_times, "store solve times (outputs then differ run to run)");
  b->Bind("baselines.savgol_window", &savgol_window);
  b->Bind("baselines.savgol_order", &savgol_order);
  b->Bind("baselines.one_euro_min_cutoff_hz", &one_euro_min_cutoff_hz);
  b->Bind("baselines.one_euro_beta", &one_euro_beta);
  b->Bind("baselines.one_euro_d_cutoff_hz", &one_euro_d_cutoff_hz);
}

RefineOptions LoadRefineOptions(const std::string& path) {
  RefineOptions options;
  formats::ConfigBinder binder;
  options.Bind(&binder);
  binder.LoadFile(path);
  const std::string problem = options.Check();
  if (!problem.empty()) throw core::UsageError(path + ": " + problem);
  return options;
}

}  // namespace dsag::refine
