#include "refine/refiner.h"

#include "formats/dataset.h"

#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <ceres/sphere_manifold.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "core/error.h"
#include "core/kinematics.h"
#include "core/rotation.h"
#include "refine/baselines.h"
#include "refine/cost_functions.h"
#include "refine/single_axis.h"
#include "refine/track.h"

namespace dsag::refine {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kRadToDeg = 57.29577951308232;

// Worst-first order of terminations, as stored in the _termination column.
enum Termination { kConvergence = 0, kNoConvergence = 1, kFailure = 2, kNotSolved = -1 };

const char* TerminationName(int t) {
  switch (t) {
    case kConvergence:
      return "convergence";
    case kNoConvergence:
      return "no_convergence";
    case kFailure:
      return "failure";
    default:
      return "";
  }
}

std::unique_ptr<ceres::LossFunction> MakeLoss(const std::string& name, double scale) {
  if (name == "cauchy") return std::make_unique<ceres::CauchyLoss>(scale);
  if (name == "huber") return std::make_unique<ceres::HuberLoss>(scale);
  if (name == "soft_l1") return std::make_unique<ceres::SoftLOneLoss>(scale);
  return nullptr;
}

ceres::Solver::Options MakeSolverOptions(const RefineOptions& o) {
  ceres::Solver::Options s;
  if (o.linear_solver == "dense_normal_cholesky") {
    s.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  } else if (o.linear_solver == "dense_qr") {
    s.linear_solver_type = ceres::DENSE_QR;
  } else if (o.linear_solver == "cgnr") {
    s.linear_solver_type = ceres::CGNR;
    s.preconditioner_type = ceres::JACOBI;
  } else {
    s.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  }
  s.max_num_iterations = o.max_iterations;
  s.function_tolerance = o.function_tolerance;
  s.gradient_tolerance = o.gradient_tolerance;
  s.parameter_tolerance = o.parameter_tolerance;
  s.num_threads = o.solver_threads;
  s.logging_type = ceres::SILENT;
  s.minimizer_progress_to_stdout = false;
  s.sparse_linear_algebra_library_type =
      o.sparse_library == "suite_sparse" ? ceres::SUITE_SPARSE : ceres::EIGEN_SPARSE;
  return s;
}

ceres::Problem::Options ProblemOptions() {
  ceres::Problem::Options p;
  // Losses and the sphere manifold are shared by many blocks and owned here.
  p.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  p.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  p.enable_fast_removal = false;
  // Blocks are built here from checked sizes; skipping the per-block checks
  // saves a noticeable part of the problem set-up.
  p.disable_all_safety_checks = true;
  return p;
}

// Records one solve in the track summary.
void Record(const ceres::Solver::Summary& s, int* termination, RefineSummary* out) {
  out->initial_cost += s.initial_cost;
  out->final_cost += s.final_cost;
  out->iterations += s.num_successful_steps + s.num_unsuccessful_steps;
  int t = kConvergence;
  if (s.termination_type == ceres::NO_CONVERGENCE) t = kNoConvergence;
  if (s.termination_type == ceres::FAILURE || s.termination_type == ceres::USER_FAILURE ||
      !s.IsSolutionUsable()) {
    t = kFailure;
    if (out->message.empty()) out->message = s.message;
  }
  *termination = std::max(*termination, t);
}

double AngleBetween(const double* A, const double* B) {
  double tr = 0;
  for (int i = 0; i < 9; ++i) tr += A[i] * B[i];  // tr(A^T B).
  return std::acos(std::clamp(0.5 * (tr - 1), -1.0, 1.0));
}

void SlerpMidpoint(const double* A, const double* B, double* M) {
  double qa[4], qb[4];
  core::RotationMatrixToQuaternion(A, qa);
  core::RotationMatrixToQuaternion(B, qb);
  const Eigen::Quaterniond q = core::Slerp(Eigen::Quaterniond(qa[0], qa[1], qa[2], qa[3]),
                                           Eigen::Quaterniond(qb[0], qb[1], qb[2], qb[3]), 0.5);
  const double v[4] = {q.w(), q.x(), q.y(), q.z()};
  core::QuaternionToRotationMatrix(v, M);
}

// Ancestors of joint k, the root joint first.
std::vector<int> Ancestors(const core::Skeleton& skeleton, int k) {
  std::vector<int> chain;
  for (int p = skeleton.parents[k]; p >= 0; p = skeleton.parents[p]) chain.push_back(p);
  std::reverse(chain.begin(), chain.end());
  return chain;
}

// Everything one track's solve reads; arrays are whole-track (T frames).
struct TrackProblem {
  const core::Skeleton* skeleton = nullptr;
  const TrackData* track = nullptr;
  const RefineOptions* options = nullptr;
  double velocity_scale = 1;             // fps / reference_fps.
  std::vector<int> body;                 // Joints with a chart rotation per frame.
  std::vector<int> slot;                 // J: index into body, or -1.
  std::vector<std::vector<int>> chains;  // Per body joint: its ancestors.
  std::vector<std::array<int, 3>> fingers;
  std::vector<double> observed_global;  // T*J*9, FK of the observed rotations.
  std::vector<double> centers;          // T*J*9 chart centres (gaps filled).
  std::vector<double> root;             // T*3 root start (gaps filled).
};

const double* Observed(const TrackProblem& p, int64_t f, int j) {
  return p.track->rotations.data() + (static_cast<size_t>(f) * p.track->num_joints + j) * 9;
}

double* Center(TrackProblem& p, int64_t f, int j) {
  return p.centers.data() + (static_cast<size_t>(f) * p.track->num_joints + j) * 9;
}

// Chart centres and root start for a segment: gaps interpolated, isolated
// outliers replaced by their neighbours' midpoint.
void InitializeSegment(TrackProblem& p, const Segment& seg) {
  const int J = p.track->num_joints;
  const std::vector<uint8_t>& usable = p.track->usable;
  const double threshold = p.options->outlier_init_deg / kRadToDeg;
  FillValueGaps(p.root.data(), 3, 3, seg, usable);
  for (int j = 0; j < J; ++j) {
    FillRotationGaps(p.centers.data() + 9 * j, 9 * static_cast<int64_t>(J), seg, usable);
    for (int64_t f = seg.begin + 1; f + 1 < seg.end; ++f) {
      if (!usable[f - 1] || !usable[f] || !usable[f + 1]) continue;
      const double* a = Observed(p, f - 1, j);
      const double* b = Observed(p, f + 1, j);
      if (AngleBetween(a, b) >= threshold) continue;
      double mid[9];
      SlerpMidpoint(a, b, mid);
      if (AngleBetween(Observed(p, f, j), mid) > threshold) std::copy_n(mid, 9, Center(p, f, j));
    }
  }
}

// Body stage on one segment; writes the refined rotations of the body joints
// and the root into `rotations` / `root_out` (whole-track arrays).
void SolveBody(TrackProblem& p, const Segment& seg, std::vector<double>* rotations,
               std::vector<double>* root_out, int* termination, RefineSummary* summary) {
  const RefineOptions& o = *p.options;
  const TrackData& track = *p.track;
  const int J = track.num_joints;
  const int nb = static_cast<int>(p.body.size());
  const int64_t N = seg.size();
  std::vector<double> omega(static_cast<size_t>(N) * nb * 3, 0.0);
  std::vector<double> root(p.root.begin() + 3 * seg.begin, p.root.begin() + 3 * seg.end);
  auto W = [&](int64_t f, int j) {
    return omega.data() + (static_cast<size_t>(f - seg.begin) * nb + p.slot[j]) * 3;
  };
  auto X = [&](int64_t f) { return root.data() + 3 * (f - seg.begin); };

  const double sv = p.velocity_scale, sa = sv * sv;
  const bool ad = o.derivatives == "autodiff";
  const auto rot_loss = MakeLoss(o.loss, o.rotation_weight * o.rotation_loss_scale);
  const auto pos_loss = MakeLoss(o.loss, o.position_weight * o.position_loss_scale);
  ceres::Problem problem(ProblemOptions());
  for (int64_t f = seg.begin; f < seg.end; ++f) problem.AddParameterBlock(X(f), 3);
  for (int64_t f = seg.begin; f < seg.end; ++f)
    for (int j : p.body) problem.AddParameterBlock(W(f, j), 3);

  for (int j : p.body) {
    for (int64_t f = seg.begin; f < seg.end; ++f) {
      if (track.usable[f])
        problem.AddResidualBlock(
            NewRotationDataCost(Observed(p, f, j), Center(p, f, j), o.rotation_weight, ad),
            rot_loss.get(), W(f, j));
      if (o.rotation_velocity_weight > 0 && f + 1 < seg.end)
        problem.AddResidualBlock(NewRotationVelocityCost(Center(p, f, j), Center(p, f + 1, j),
                                                         o.rotation_velocity_weight * sv, ad),
                                 nullptr, W(f, j), W(f + 1, j));
      if (o.rotation_acceleration_weight > 0 && f > seg.begin && f + 1 < seg.end)
        problem.AddResidualBlock(
            NewRotationAccelerationCost(Center(p, f - 1, j), Center(p, f, j), Center(p, f + 1, j),
                                        o.rotation_acceleration_weight * sa, ad),
            nullptr, W(f - 1, j), W(f, j), W(f + 1, j));
    }
  }
  for (int64_t f = seg.begin; f < seg.end; ++f) {
    if (o.root_velocity_weight > 0 && f + 1 < seg.end)
      problem.AddResidualBlock(new VelocityCost<3>(o.root_velocity_weight * sv), nullptr, X(f),
                               X(f + 1));
    if (o.root_acceleration_weight > 0 && f > seg.begin && f + 1 < seg.end)
      problem.AddResidualBlock(new AccelerationCost<3>(o.root_acceleration_weight * sa), nullptr,
                               X(f - 1), X(f), X(f + 1));
  }

  // Every block so far is per joint: with CGNR they form the preconditioner
  // (factored cheaply, joint by joint), and CG handles the chain coupling of
  // the FK terms below.
  std::vector<ceres::ResidualBlockId> per_joint;
  problem.GetResidualBlocks(&per_joint);

  // FK position terms: one block per joint and frame, on its chain only.
  const bool motion_terms = o.position_velocity_weight > 0 || o.position_acceleration_weight > 0;
  if (o.position_weight > 0 || motion_terms) {
    std::vector<double> centers, offsets;
    std::vector<double*> blocks;
    for (int k : p.body) {
      const std::vector<int>& chain = p.chains[p.slot[k]];
      const int n = static_cast<int>(chain.size());
      offsets.clear();
      for (int c : chain)
        offsets.insert(offsets.end(), &track.offsets[3 * c], &track.offsets[3 * c] + 3);
      offsets.insert(offsets.end(), &track.offsets[3 * k], &track.offsets[3 * k] + 3);
      auto gather = [&](int64_t f0, int m) {
        centers.clear();
        blocks.clear();
        for (int64_t f = f0; f < f0 + m; ++f) {
          blocks.push_back(X(f));
          for (int c : chain) {
            const double* C = Center(p, f, c);
            centers.insert(centers.end(), C, C + 9);
            blocks.push_back(W(f, c));
          }
        }
      };
      for (int64_t f = seg.begin; f < seg.end; ++f) {
        if (o.position_weight > 0 && track.usable[f]) {
          gather(f, 1);
          const double* target = track.joints.data() + (static_cast<size_t>(f) * J + k) * 3;
          problem.AddResidualBlock(
              new JointPositionCost(n, centers.data(), offsets.data(), target, o.position_weight),
              pos_loss.get(), blocks);
        }
        if (o.position_velocity_weight > 0 && f + 1 < seg.end) {
          gather(f, 2);
          problem.AddResidualBlock(new JointDifferenceCost(2, n, centers.data(), offsets.data(),
                                                           o.position_velocity_weight * sv),
                                   nullptr, blocks);
        }
        if (o.position_acceleration_weight > 0 && f > seg.begin && f + 1 < seg.end) {
          gather(f - 1, 3);
          problem.AddResidualBlock(new JointDifferenceCost(3, n, centers.data(), offsets.data(),
                                                           o.position_acceleration_weight * sa),
                                   nullptr, blocks);
        }
      }
    }
  }

  ceres::Solver::Options solver = MakeSolverOptions(o);
  if (solver.linear_solver_type == ceres::CGNR &&
      problem.NumResidualBlocks() > static_cast<int>(per_joint.size())) {
    solver.preconditioner_type = ceres::SUBSET;
    solver.residual_blocks_for_subset_preconditioner.insert(per_joint.begin(), per_joint.end());
  }
  ceres::Solver::Summary s;
  ceres::Solve(solver, &problem, &s);
  Record(s, termination, summary);
  for (int64_t f = seg.begin; f < seg.end; ++f) {
    for (int j : p.body)
      ChartRotation(Center(p, f, j), W(f, j),
                    rotations->data() + (static_cast<size_t>(f) * J + j) * 9);
    std::copy_n(X(f), 3, root_out->data() + 3 * f);
  }
}

// Finger stage on one segment: one axis per finger joint, one angle per frame.
void SolveFingers(TrackProblem& p, const Segment& seg, std::vector<double>* rotations,
                  int* termination, RefineSummary* summary) {
  const RefineOptions& o = *p.options;
  const TrackData& track = *p.track;
  const int J = track.num_joints;
  const int nf = static_cast<int>(p.fingers.size());
  const int64_t N = seg.size();
  if (nf == 0) return;
  const std::vector<uint8_t>& usable = track.usable;
  std::vector<uint8_t> used(track.num_frames, 0);
  for (int64_t f = seg.begin; f < seg.end; ++f) used[f] = usable[f];

  // Start: the single-axis fit of the observations, angles clamped inside the
  // bounds, gaps interpolated.
  std::vector<double> axes(static_cast<size_t>(nf) * 9);
  std::vector<double> theta(static_cast<size_t>(N) * nf * 3, 0.0);
  const double margin = 1e-6 * (o.finger_angle_max - o.finger_angle_min);
  for (int c = 0; c < nf; ++c) {
    for (int i = 0; i < 3; ++i) {
      const int j = p.fingers[c][i];
      const SingleAxisFit fit = FitSingleAxis(Observed(p, 0, j), track.num_frames,
                                              9 * static_cast<int64_t>(J), used.data());
      std::copy_n(fit.axis.data(), 3, axes.data() + 9 * c + 3 * i);
      for (int64_t f = seg.begin; f < seg.end; ++f)
        theta[(static_cast<size_t>(f - seg.begin) * nf + c) * 3 + i] =
            std::clamp(fit.angles[f], o.finger_angle_min + margin, o.finger_angle_max - margin);
    }
  }
  const Segment local{0, N};
  std::vector<uint8_t> local_usable(usable.begin() + seg.begin, usable.begin() + seg.end);
  FillValueGaps(theta.data(), 3 * nf, 3 * nf, local, local_usable);
  auto A = [&](int c, int i) { return axes.data() + 9 * c + 3 * i; };
  auto TH = [&](int64_t f, int c) {
    return theta.data() + (static_cast<size_t>(f - seg.begin) * nf + c) * 3;
  };

  const double sv = p.velocity_scale, sa = sv * sv;
  const bool ad = o.derivatives == "autodiff";
  // Three joints share a block, so the loss bends at sqrt(3) times the
  // per-rotation scale.
  const auto rot_loss =
      MakeLoss(o.loss, o.finger_rotation_weight * o.rotation_loss_scale * std::sqrt(3.0));
  const auto pos_loss =
      MakeLoss(o.loss, o.finger_position_weight * o.position_loss_scale * std::sqrt(2.0));
  ceres::SphereManifold<3> sphere;
  ceres::Problem problem(ProblemOptions());
  for (int c = 0; c < nf; ++c)
    for (int i = 0; i < 3; ++i) problem.AddParameterBlock(A(c, i), 3, &sphere);
  for (int64_t f = seg.begin; f < seg.end; ++f) {
    for (int c = 0; c < nf; ++c) {
      double* th = TH(f, c);
      problem.AddParameterBlock(th, 3);
      for (int i = 0; i < 3; ++i) {
        problem.SetParameterLowerBound(th, i, o.finger_angle_min);
        problem.SetParameterUpperBound(th, i, o.finger_angle_max);
      }
    }
  }
  for (int c = 0; c < nf; ++c) {
    const std::array<int, 3>& chain = p.fingers[c];
    const int wrist = p.skeleton->parents[chain[0]];
    double offsets[9];
    for (int i = 0; i < 3; ++i) std::copy_n(&track.offsets[3 * chain[i]], 3, offsets + 3 * i);
    if (o.finger_axis_bone_weight > 0) {
      // Bones of the three joints: towards the next joint; the distal one
      // has no child and continues its own bone.
      const double* bones[3] = {offsets + 3, offsets + 6, offsets + 6};
      for (int i = 0; i < 3; ++i)
        if (bones[i][0] != 0 || bones[i][1] != 0 || bones[i][2] != 0)
          problem.AddResidualBlock(new FingerAxisPriorCost(bones[i], o.finger_axis_bone_weight),
                                   nullptr, A(c, i));
    }
    for (int64_t f = seg.begin; f < seg.end; ++f) {
      double* th = TH(f, c);
      if (usable[f]) {
        double observed[27];
        for (int i = 0; i < 3; ++i) std::copy_n(Observed(p, f, chain[i]), 9, observed + 9 * i);
        problem.AddResidualBlock(NewFingerRotationCost(observed, o.finger_rotation_weight, ad),
                                 rot_loss.get(), A(c, 0), A(c, 1), A(c, 2), th);
        if (o.finger_position_weight > 0) {
          // Observed joints 2 and 3 in the observed wrist frame.
          const double* G = p.observed_global.data() + (static_cast<size_t>(f) * J + wrist) * 9;
          const double* xw = track.joints.data() + (static_cast<size_t>(f) * J + wrist) * 3;
          double targets[6];
          for (int i = 0; i < 2; ++i) {
            const double* x = track.joints.data() + (static_cast<size_t>(f) * J + chain[i + 1]) * 3;
            for (int r = 0; r < 3; ++r)
              targets[3 * i + r] =
                  G[r] * (x[0] - xw[0]) + G[3 + r] * (x[1] - xw[1]) + G[6 + r] * (x[2] - xw[2]);
          }
          problem.AddResidualBlock(
              NewFingerPositionCost(offsets, targets, o.finger_position_weight, ad), pos_loss.get(),
              A(c, 0), A(c, 1), th);
        }
      }
      if (o.finger_velocity_weight > 0 && f + 1 < seg.end)
        problem.AddResidualBlock(new VelocityCost<3>(o.finger_velocity_weight * sv), nullptr, th,
                                 TH(f + 1, c));
      if (o.finger_acceleration_weight > 0 && f > seg.begin && f + 1 < seg.end)
        problem.AddResidualBlock(new AccelerationCost<3>(o.finger_acceleration_weight * sa),
                                 nullptr, TH(f - 1, c), th, TH(f + 1, c));
      if (o.finger_prior_weight > 0)
        problem.AddResidualBlock(
            new FingerAnglePriorCost(o.finger_prior_min, o.finger_prior_max, o.finger_prior_weight),
            nullptr, th);
    }
  }

  ceres::Solver::Summary s;
  ceres::Solve(MakeSolverOptions(o), &problem, &s);
  Record(s, termination, summary);
  for (int c = 0; c < nf; ++c)
    for (int i = 0; i < 3; ++i) {
      const double* a = A(c, i);
      for (int64_t f = seg.begin; f < seg.end; ++f) {
        const double t = TH(f, c)[i];
        const double aa[3] = {a[0] * t, a[1] * t, a[2] * t};
        core::AngleAxisToRotationMatrix(
            aa, rotations->data() + (static_cast<size_t>(f) * J + p.fingers[c][i]) * 9);
      }
    }
}

// Mean over finger joints of the off-axis distance, degrees; frames where
// used[t] (all when null).
double MeanOffAxisDeg(const std::vector<std::array<int, 3>>& fingers, const double* rotations,
                      int64_t T, int J, const uint8_t* used) {
  if (fingers.empty()) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0;
  int n = 0;
  for (const auto& chain : fingers)
    for (int j : chain) {
      const SingleAxisFit fit =
          FitSingleAxis(rotations + 9 * j, T, 9 * static_cast<int64_t>(J), used);
      if (fit.frames == 0) continue;
      sum += fit.mean_off_axis_rad;
      ++n;
    }
  return n > 0 ? sum / n * kRadToDeg : std::numeric_limits<double>::quiet_NaN();
}

// The frames' own values, each usable frame a segment of its own.
std::vector<Segment> FrameSegments(const std::vector<uint8_t>& usable) {
  std::vector<Segment> out;
  for (int64_t f = 0; f < static_cast<int64_t>(usable.size()); ++f)
    if (usable[f]) out.push_back({f, f + 1});
  return out;
}

// The refine_method code, from the dataset format's one table of codes.
int MethodCode(const std::string& method) {
  for (const formats::ColumnCode& c : *formats::ColumnCodes("refine_method"))
    if (method == c.name) return c.value;
  return 0;  // "none"
}

}  // namespace

const char* StatusName(RefineStatus status) {
  switch (status) {
    case RefineStatus::kOk:
      return "ok";
    case RefineStatus::kNotConverged:
      return "not_converged";
    case RefineStatus::kFailed:
      return "failed";
    case RefineStatus::kTooShort:
      return "too_short";
    case RefineStatus::kEmpty:
      return "empty";
    case RefineStatus::kUnrefined:
      return "unrefined";
  }
  return "unknown";
}

RefineSummary RefineActor(const core::Skeleton& skeleton, core::ActorMotion* motion,
                          const RefineOptions& options, double fps) {
  const std::string problem = options.Check();
  if (!problem.empty()) throw core::UsageError("refine options: " + problem);
  if (!(fps > 0) || !std::isfinite(fps))
    throw core::UsageError("refine: fps must be > 0, found " + std::to_string(fps));
  core::CheckForwardKinematicsSkeleton(skeleton.parents);
  const auto start = Clock::now();
  RefineSummary summary;
  const TrackData track = PrepareTrack(skeleton, *motion);
  const int64_t T = track.num_frames;
  const int J = track.num_joints;
  summary.num_frames = T;
  summary.unusable_frames = track.unusable_frames;
  for (int64_t f = 0; f < T; ++f) summary.observed_frames += track.usable[f];
  auto finish = [&](RefineStatus status) {
    summary.status = status;
    summary.time_s = std::chrono::duration<double>(Clock::now() - start).count();
    return summary;
  };
  if (T == 0) return finish(RefineStatus::kEmpty);

  const std::vector<std::array<int, 3>> fingers =
      options.fingers == "single_axis" ? FingerChains(skeleton) : std::vector<std::array<int, 3>>{};
  const std::vector<std::array<int, 3>> all_fingers = FingerChains(skeleton);
  summary.off_axis_raw_deg =
      MeanOffAxisDeg(all_fingers, track.rotations.data(), T, J, track.usable.data());
  auto write_unrefined = [&] {
    WriteTrack(skeleton, track, FrameSegments(track.usable), track.rotations, track.root, motion);
  };
  auto measure_after = [&] {
    std::vector<double> R(static_cast<size_t>(T) * J * 9);
    std::vector<double> s6(motion->rotations_6d.begin(), motion->rotations_6d.end());
    core::SixdToRotationMatrices(s6.data(), static_cast<int64_t>(T) * J, R.data());
    summary.off_axis_deg = MeanOffAxisDeg(all_fingers, R.data(), T, J, motion->valid.data());
  };

  if (options.method == "none") {
    write_unrefined();
    measure_after();
    return finish(RefineStatus::kUnrefined);
  }
  if (summary.observed_frames == 0) {
    write_unrefined();
    summary.message = "no usable frame";
    return finish(RefineStatus::kEmpty);
  }
  const std::vector<Segment> segments = FindSegments(track.usable, options.max_gap_frames);
  summary.segments = static_cast<int>(segments.size());
  bool any_long = false;
  for (const Segment& s : segments) {
    any_long = any_long || s.size() >= 2;
    for (int64_t f = s.begin; f < s.end; ++f) summary.filled_frames += !track.usable[f];
  }
  if (!any_long) {
    WriteTrack(skeleton, track, segments, track.rotations, track.root, motion);
    measure_after();
    summary.message = "no segment of two or more frames";
    return finish(RefineStatus::kTooShort);
  }

  std::vector<double> rotations = track.rotations;
  std::vector<double> root = track.root;
  if (options.method == "savgol" || options.method == "one-euro") {
    SmoothSegments(options.method == "savgol" ? Baseline::kSavitzkyGolay : Baseline::kOneEuro,
                   options, fps, J, segments, track.usable, &rotations, &root);
    WriteTrack(skeleton, track, segments, std::move(rotations), std::move(root), motion);
    measure_after();
    return finish(RefineStatus::kOk);
  }

  TrackProblem p;
  p.skeleton = &skeleton;
  p.track = &track;
  p.options = &options;
  p.velocity_scale = fps / options.reference_fps;
  p.fingers = fingers;
  p.slot.assign(J, -1);
  std::vector<uint8_t> in_finger(J, 0);
  for (const auto& chain : fingers)
    for (int j : chain) in_finger[j] = 1;
  const bool keep_fingers = options.fingers == "keep";
  std::vector<uint8_t> kept(J, 0);
  if (keep_fingers)
    for (const auto& chain : all_fingers)
      for (int j : chain) kept[j] = 1;
  for (int j = 0; j < J; ++j) {
    if (in_finger[j] || kept[j]) continue;
    p.slot[j] = static_cast<int>(p.body.size());
    p.body.push_back(j);
    p.chains.push_back(Ancestors(skeleton, j));
  }
  p.centers = track.rotations;
  p.root = track.root;
  if (!fingers.empty()) {
    std::vector<double> unused(static_cast<size_t>(T) * J * 3);
    p.observed_global.resize(static_cast<size_t>(T) * J * 9);
    core::ForwardKinematicsMatrices(skeleton.parents, T, track.rotations.data(),
                                    track.offsets.data(), track.root.data(), unused.data(),
                                    p.observed_global.data());
  }

  int termination = kNotSolved;
  for (const Segment& seg : segments) {
    if (seg.size() < 2) continue;
    InitializeSegment(p, seg);
    // Kept fingers take their filled centres (the observations in the
    // observed frames).
    for (int64_t f = seg.begin; f < seg.end; ++f)
      for (int j = 0; j < J; ++j)
        if (kept[j])
          std::copy_n(Center(p, f, j), 9, rotations.data() + (static_cast<size_t>(f) * J + j) * 9);
    SolveBody(p, seg, &rotations, &root, &termination, &summary);
    SolveFingers(p, seg, &rotations, &termination, &summary);
  }
  summary.termination = TerminationName(termination);
  bool finite = true;
  for (double v : rotations) finite = finite && std::isfinite(v);
  for (double v : root) finite = finite && std::isfinite(v);
  if (!finite && summary.message.empty()) summary.message = "solution not finite";
  const bool failed = termination == kFailure || !finite ||
                      (termination == kNoConvergence && !options.accept_not_converged);
  if (failed) {
    if (summary.message.empty()) summary.message = "solver did not converge";
    write_unrefined();
    measure_after();
    return finish(RefineStatus::kFailed);
  }
  WriteTrack(skeleton, track, segments, std::move(rotations), std::move(root), motion);
  measure_after();
  return finish(termination == kNoConvergence ? RefineStatus::kNotConverged : RefineStatus::kOk);
}

SequenceSummary RefineSequence(const core::Skeleton& skeleton, core::Sequence* sequence,
                               const RefineOptions& options) {
  SequenceSummary out;
  const auto start = Clock::now();
  int worst = 0;
  for (size_t a = 0; a < sequence->actors.size(); ++a) {
    RefineSummary s = RefineActor(skeleton, &sequence->actors[a], options, sequence->fps);
    // Severity order for the sequence status: failed worst, then not
    // converged; too short and empty tracks are not failures.
    const int severity = s.status == RefineStatus::kFailed         ? 2
                         : s.status == RefineStatus::kNotConverged ? 1
                                                                   : 0;
    if (severity > worst) {
      worst = severity;
      out.status = s.status;
    }
    if (s.status == RefineStatus::kFailed && options.on_failure == "reject") {
      out.rejected = true;
      out.reject_detail += "actor " + std::to_string(a) + ": " + s.message + "; ";
    }
    const std::string prefix = "refine_p" + std::to_string(a) + "_";
    auto& c = sequence->columns;
    c[prefix + "status"] = static_cast<double>(s.status);
    c[prefix + "initial_cost"] = s.initial_cost;
    c[prefix + "final_cost"] = s.final_cost;
    c[prefix + "iterations"] = s.iterations;
    int term = kNotSolved;
    for (int t : {kConvergence, kNoConvergence, kFailure})
      if (s.termination == TerminationName(t)) term = t;
    c[prefix + "termination"] = term;
    if (options.record_times) c[prefix + "time_s"] = s.time_s;
    c[prefix + "off_axis_raw_deg"] = s.off_axis_raw_deg;
    c[prefix + "off_axis_deg"] = s.off_axis_deg;
    c[prefix + "filled_frames"] = static_cast<double>(s.filled_frames);
    c[prefix + "unusable_frames"] = static_cast<double>(s.unusable_frames);
    c[prefix + "segments"] = s.segments;
    out.actors.push_back(std::move(s));
  }
  if (worst == 0 && !out.actors.empty()) {
    // No failure: ok unless every actor is short/empty/unrefined, then the
    // first actor's status tells why.
    out.status = out.actors[0].status;
    for (const auto& s : out.actors)
      if (s.status == RefineStatus::kOk) out.status = RefineStatus::kOk;
  }
  sequence->columns["refine_method"] = MethodCode(options.method);
  sequence->columns["refine_status"] = static_cast<double>(out.status);
  if (options.record_times)
    sequence->columns["refine_time_s"] =
        std::chrono::duration<double>(Clock::now() - start).count();
  return out;
}

DatasetRefineReport RefineDataset(core::Dataset* dataset, const RefineOptions& options,
                                  core::ProgressBar* progress) {
  const std::string problem = options.Check();
  if (!problem.empty()) throw core::UsageError("refine options: " + problem);
  const auto start = Clock::now();
  DatasetRefineReport report;
  const size_t n = dataset->sequences.size();
  std::vector<SequenceSummary> results(n);
  std::vector<std::string> errors(n);
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, n, 1), [&](const tbb::blocked_range<size_t>& r) {
          for (size_t i = r.begin(); i != r.end(); ++i) {
            try {
              results[i] = RefineSequence(dataset->skeleton, &dataset->sequences[i], options);
            } catch (const core::InputError& e) {
              // A malformed sequence cannot be kept: it is rejected whatever
              // on_failure says, and the others go on.
              errors[i] = e.what();
            }
            if (progress != nullptr) progress->Increment();
          }
        });
  });
  std::vector<core::Sequence> kept;
  kept.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    core::Sequence& s = dataset->sequences[i];
    ++report.sequences;
    for (const auto& a : s.actors) report.frames += static_cast<int64_t>(a.valid.size());
    if (!errors[i].empty() || results[i].rejected) {
      ++report.rejected;
      if (progress != nullptr) progress->IncrementExtra();
      dataset->rejects.push_back({s.name, errors[i].empty() ? "refine_failed" : "refine_bad_input",
                                  errors[i].empty() ? results[i].reject_detail : errors[i]});
      continue;
    }
    switch (results[i].status) {
      case RefineStatus::kOk:
        ++report.ok;
        break;
      case RefineStatus::kNotConverged:
        ++report.not_converged;
        break;
      case RefineStatus::kFailed:
        ++report.failed;
        break;
      case RefineStatus::kTooShort:
      case RefineStatus::kEmpty:
        ++report.too_short;
        break;
      case RefineStatus::kUnrefined:
        ++report.ok;
        break;
    }
    kept.push_back(std::move(s));
  }
  dataset->sequences = std::move(kept);
  report.time_s = std::chrono::duration<double>(Clock::now() - start).count();
  return report;
}

}  // namespace dsag::refine
