#include "synth/corruption.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <tuple>

#include "core/error.h"
#include "core/kinematics.h"
#include "core/rest_template.h"
#include "core/skeleton.h"
#include "synth/random.h"

namespace dsag::synth {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kDeg = M_PI / 180.0;
constexpr int kSmplxJoints = 55;
constexpr int kFingerJoints = 30;  // smplh52 joints 22..51.

// Streams of one sequence's corruption RNG.
enum Stream : uint64_t {
  kGapStream = 1,
  kOutlierStream,
  kSwapStream,
  kTwistStream,
  kNoiseStream,
  kBystanderStream,
  kShuffleStream,
  kBetaStream,
};

Matrix3d Rot(const Vector3d& axis, double angle) {
  if (angle == 0.0 || axis.norm() == 0.0) return Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

// Exp of a random tangent vector with per-axis sd sigma (radians).
Matrix3d Noise(SynthRng* rng, double sigma) {
  if (sigma <= 0.0) return Matrix3d::Identity();
  const Vector3d v(rng->Normal(0, sigma), rng->Normal(0, sigma), rng->Normal(0, sigma));
  return Rot(v, v.norm());
}

// A random unit vector.
Vector3d RandomAxis(SynthRng* rng) {
  Vector3d v;
  do {
    v = Vector3d(rng->Normal(), rng->Normal(), rng->Normal());
  } while (v.norm() < 1e-6);
  return v.normalized();
}

// Mirror in x of a rotation: M R M with M = diag(-1, 1, 1).
Matrix3d MirrorRotation(const Matrix3d& R) {
  Matrix3d M = Matrix3d::Identity();
  M(0, 0) = -1;
  return M * R * M;
}

Matrix3d FromRowMajor(const double* r) {
  Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = r[3 * i + j];
  return m;
}

const core::Skeleton& Smplx() {
  static const core::Skeleton kSkeleton = core::MakeSkeleton(core::Topology::kSmplx55);
  return kSkeleton;
}

// Runs of frames [first, last] of a track of T frames: `count` runs of
// lengths in [min_len, max_len], not overlapping, away from the first and
// last frame so that every track starts and ends observed.
std::vector<std::pair<int, int>> DrawRuns(SynthRng* rng, int T, int count, int min_len,
                                          int max_len) {
  std::vector<std::pair<int, int>> runs;
  for (int k = 0; k < count; ++k) {
    const int len = rng->UniformInt(min_len, max_len);
    if (T - 2 - len < 1) continue;
    for (int attempt = 0; attempt < 8; ++attempt) {
      const int first = rng->UniformInt(1, T - 1 - len);
      const int last = first + len - 1;
      bool clash = false;
      for (const auto& r : runs)
        if (first <= r.second + 1 && last >= r.first - 1) clash = true;
      if (!clash) {
        runs.emplace_back(first, last);
        break;
      }
    }
  }
  std::sort(runs.begin(), runs.end());
  return runs;
}

// The smplh52 bone direction of finger joint j (the direction to its child,
// or its own offset for a last joint) in its rest frame.
Vector3d FingerBone(const std::vector<double>& offsets52, int j) {
  const bool last = (j - 22) % 3 == 2;
  const int k = last ? j : j + 1;
  Vector3d d(offsets52[3 * k], offsets52[3 * k + 1], offsets52[3 * k + 2]);
  return d.normalized();
}

struct TrackPlan {
  std::vector<uint8_t> present;  // Per frame.
  std::vector<uint8_t> outlier;  // Per frame.
  std::vector<uint8_t> swapped;  // Per frame.
  double twist_rad = 0.0;
  std::array<double, kFingerJoints> twist_rate{}, twist_phase{};
};

}  // namespace

std::string SynthCameraOptions::Check() const {
  if (azimuths_deg.empty()) return "camera.azimuths_deg must name at least one camera";
  if (facing_camera.empty()) return "camera.facing_camera needs one entry per replication";
  for (int c : facing_camera)
    if (c < 1 || c > static_cast<int>(azimuths_deg.size()))
      return "camera.facing_camera entries must be camera numbers in [1, " +
             std::to_string(azimuths_deg.size()) + "], got " + std::to_string(c);
  if (!(distance_min_m > 0.5) || !(distance_max_m >= distance_min_m))
    return "camera.distance_min_m must exceed 0.5 and not exceed distance_max_m";
  if (!(height_min_m >= 0) || !(height_max_m >= height_min_m))
    return "camera.height_min_m must be >= 0 and not exceed height_max_m";
  if (image_width < 16 || image_height < 16) return "camera image size must be at least 16x16";
  if (!(focal_px > 0)) return "camera.focal_px must be positive";
  if (!(facing_jitter_deg >= 0)) return "camera.facing_jitter_deg must be >= 0";
  if (!(side_view_deg > 0 && side_view_deg <= 180))
    return "camera.side_view_deg must be in (0, 180]";
  return "";
}

std::string SynthCorruptionOptions::Check() const {
  auto prob = [](double p) { return p >= 0.0 && p <= 1.0; };
  if (!(body_rotation_sigma_deg >= 0) || !(finger_rotation_sigma_deg >= 0))
    return "corruption rotation sigmas must be >= 0";
  if (!prob(finger_twist_probability) || !prob(outlier_rate) || !prob(gap_probability) ||
      !prob(spurious_probability) || !prob(hand_swap_probability))
    return "corruption probabilities and rates must be in [0, 1]";
  if (!(finger_twist_deg >= 0) || !(outlier_rotation_deg >= 0) || !(outlier_root_m >= 0))
    return "corruption amplitudes must be >= 0";
  if (!(root_sigma_m >= 0) || !(root_depth_sigma_m >= 0))
    return "corruption root sigmas must be >= 0";
  if (gap_max_count < 0) return "corruption.gap_max_count must be >= 0";
  if (gap_min_frames < 1 || gap_max_frames < gap_min_frames)
    return "corruption gap lengths need 1 <= gap_min_frames <= gap_max_frames";
  if (hand_swap_min_frames < 1 || hand_swap_max_frames < hand_swap_min_frames)
    return "corruption hand swap lengths need 1 <= hand_swap_min_frames <= hand_swap_max_frames";
  if (spurious_min_frames < 1) return "corruption.spurious_min_frames must be >= 1";
  if (!(spurious_depth_m >= 0)) return "corruption.spurious_depth_m must be >= 0";
  return "";
}

int SmplxFromSmplh52(int joint) { return joint < 22 ? joint : joint + 3; }

SynthCamera MakeSynthCamera(double azimuth_deg, double distance_m, double height_m,
                            const SynthCameraOptions& options) {
  SynthCamera cam;
  const double a = azimuth_deg * kDeg;
  const Vector3d position(distance_m * std::sin(a), height_m, distance_m * std::cos(a));
  const Vector3d target(0.0, 1.0, 0.0);
  const Vector3d z = (target - position).normalized();
  const Vector3d x = z.cross(Vector3d(0, 1, 0)).normalized();  // Right.
  const Vector3d y = z.cross(x);                               // Down.
  for (int c = 0; c < 3; ++c) {
    cam.camera_from_world[c] = x[c];
    cam.camera_from_world[3 + c] = y[c];
    cam.camera_from_world[6 + c] = z[c];
    cam.position[c] = position[c];
  }
  cam.image_width = options.image_width;
  cam.image_height = options.image_height;
  cam.focal_px = options.focal_px;
  return cam;
}

std::array<double, 2> ProjectToImage(const SynthCamera& camera, const double* p) {
  const double z = std::max(p[2], 1e-3);
  return {camera.focal_px * p[0] / z + 0.5 * camera.image_width,
          camera.focal_px * p[1] / z + 0.5 * camera.image_height};
}

SynthObservation ObserveSynthSequence(const std::vector<SynthActorMotion>& actors,
                                      const SynthCamera& camera, double fps,
                                      const SynthCorruptionOptions& options, double side_view_deg,
                                      uint64_t seed) {
  const std::string problem = options.Check();
  if (!problem.empty()) throw core::UsageError("synth: " + problem);
  if (actors.empty()) throw core::UsageError("synth: a sequence needs at least one actor");
  const int T = static_cast<int>(actors[0].root.size() / 3);
  SynthObservation obs;
  obs.camera = camera;
  obs.num_frames = T;
  obs.fps = fps;
  const Matrix3d Rcw = FromRowMajor(camera.camera_from_world.data());
  const Vector3d C(camera.position[0], camera.position[1], camera.position[2]);

  // Everyone seen: the actors, then possibly a bystander.
  std::vector<SynthActorMotion> bystanders;
  std::vector<std::pair<int, int>> bystander_spans;
  {
    SynthRng rng(DeriveSeed(seed, 0, kBystanderStream));
    if (rng.Bernoulli(options.spurious_probability) && T >= options.spurious_min_frames) {
      const int len = rng.UniformInt(options.spurious_min_frames, T);
      const int first = rng.UniformInt(0, T - len);
      // Behind the stage centre as seen from the camera, a little to one side.
      Vector3d away(-C.x(), 0.0, -C.z());
      away.normalize();
      const Vector3d lateral(away.z(), 0.0, -away.x());
      const Vector3d spot =
          (1.0 + options.spurious_depth_m) * away + rng.Uniform(-1.2, 1.2) * lateral;
      const double yaw = rng.Uniform(-M_PI, M_PI);
      const double height = rng.Uniform(1.55, 1.90);
      SynthActorMotion m = PerformBystander(len, fps, height, spot.x(), spot.z(), yaw, rng.Next());
      bystanders.push_back(std::move(m));
      bystander_spans.emplace_back(first, first + len - 1);
    }
  }
  const int num_actors = static_cast<int>(actors.size());
  const int num_people = num_actors + static_cast<int>(bystanders.size());

  const core::Skeleton& smplx = Smplx();
  SynthRng beta_rng(DeriveSeed(seed, 0, kBetaStream));
  for (int p = 0; p < num_people; ++p) {
    SynthPerson person;
    person.bystander = p >= num_actors;
    const SynthActorMotion& m = p < num_actors ? actors[p] : bystanders[p - num_actors];
    person.height_m = m.height_m;
    person.rest_offsets = core::RestOffsets(smplx, m.height_m);
    person.betas[0] = static_cast<float>((m.height_m - 1.70) / 0.08 + beta_rng.Normal(0, 0.1));
    for (int k = 1; k < 10; ++k) person.betas[k] = static_cast<float>(beta_rng.Normal(0, 0.3));
    obs.people.push_back(std::move(person));
  }

  // Defect plans of the actor tracks.
  std::vector<TrackPlan> plans(num_people);
  for (int p = 0; p < num_people; ++p) {
    TrackPlan& plan = plans[p];
    plan.present.assign(T, 0);
    plan.outlier.assign(T, 0);
    plan.swapped.assign(T, 0);
    if (p >= num_actors) {
      const auto span = bystander_spans[p - num_actors];
      for (int t = span.first; t <= span.second; ++t) plan.present[t] = 1;
      obs.defects.push_back({"spurious", p, span.first, span.second, 0.0});
      continue;
    }
    std::fill(plan.present.begin(), plan.present.end(), 1);
    SynthRng gap_rng(DeriveSeed(seed, p, kGapStream));
    if (gap_rng.Bernoulli(options.gap_probability) && options.gap_max_count > 0) {
      const int count = gap_rng.UniformInt(1, options.gap_max_count);
      for (const auto& run :
           DrawRuns(&gap_rng, T, count, options.gap_min_frames, options.gap_max_frames)) {
        for (int t = run.first; t <= run.second; ++t) plan.present[t] = 0;
        obs.defects.push_back({"gap", p, run.first, run.second, 0.0});
      }
    }
    SynthRng outlier_rng(DeriveSeed(seed, p, kOutlierStream));
    for (int t = 0; t < T; ++t) {
      if (outlier_rng.Bernoulli(options.outlier_rate) && plan.present[t]) {
        plan.outlier[t] = 1;
        obs.defects.push_back({"outlier", p, t, t, options.outlier_rotation_deg});
      }
    }
    SynthRng swap_rng(DeriveSeed(seed, p, kSwapStream));
    if (swap_rng.Bernoulli(options.hand_swap_probability)) {
      for (const auto& run :
           DrawRuns(&swap_rng, T, 1, options.hand_swap_min_frames, options.hand_swap_max_frames)) {
        for (int t = run.first; t <= run.second; ++t) plan.swapped[t] = 1;
        obs.defects.push_back({"hand_swap", p, run.first, run.second, 0.0});
      }
    }
    SynthRng twist_rng(DeriveSeed(seed, p, kTwistStream));
    if (twist_rng.Bernoulli(options.finger_twist_probability) && options.finger_twist_deg > 0) {
      plan.twist_rad = twist_rng.Uniform(0.5, 1.0) * options.finger_twist_deg * kDeg;
      for (int k = 0; k < kFingerJoints; ++k) {
        plan.twist_rate[k] = twist_rng.Uniform(0.2, 0.8);  // Hz
        plan.twist_phase[k] = twist_rng.Uniform(0.0, 2 * M_PI);
      }
      obs.defects.push_back({"finger_twist", p, 0, T - 1, plan.twist_rad / kDeg});
    }
  }
  if (std::abs(camera.view_angle_deg) >= side_view_deg)
    obs.defects.push_back({"side_view", -1, 0, T - 1, camera.view_angle_deg});
  std::sort(obs.defects.begin(), obs.defects.end(), [](const SynthDefect& a, const SynthDefect& b) {
    return std::tie(a.kind, a.person, a.first_frame) < std::tie(b.kind, b.person, b.first_frame);
  });

  // Detections, frame by frame.
  const double sb = options.body_rotation_sigma_deg * kDeg;
  const double sf = options.finger_rotation_sigma_deg * kDeg;
  SynthRng shuffle_rng(DeriveSeed(seed, 0, kShuffleStream));
  std::vector<SynthRng> noise;
  for (int p = 0; p < num_people; ++p) noise.emplace_back(DeriveSeed(seed, p, kNoiseStream));
  std::vector<double> local(kSmplxJoints * 9), globals(kSmplxJoints * 9), pos(kSmplxJoints * 3);
  const double zero_root[3] = {0, 0, 0};
  for (int t = 0; t < T; ++t) {
    const size_t frame_begin = obs.detections.size();
    for (int p = 0; p < num_people; ++p) {
      const TrackPlan& plan = plans[p];
      if (!plan.present[t]) continue;
      const bool bystander = p >= num_actors;
      const SynthActorMotion& m = bystander ? bystanders[p - num_actors] : actors[p];
      const int tm = bystander ? t - bystander_spans[p - num_actors].first : t;
      SynthRng& rng = noise[p];
      std::array<Matrix3d, 52> R;
      for (int j = 0; j < 52; ++j)
        R[j] = FromRowMajor(&m.rotations[(static_cast<size_t>(tm) * 52 + j) * 9]);
      // The estimator sees the root in camera axes.
      R[0] = Rcw * R[0];
      for (int j = 0; j < 22; ++j) R[j] = R[j] * Noise(&rng, sb);
      for (int j = 22; j < 52; ++j) {
        if (plan.twist_rad > 0) {
          const int k = j - 22;
          const double a = plan.twist_rad *
                           std::sin(2 * M_PI * plan.twist_rate[k] * t / fps + plan.twist_phase[k]);
          R[j] = R[j] * Rot(FingerBone(m.rest_offsets, j), a);
        }
        R[j] = R[j] * Noise(&rng, sf);
      }
      Vector3d root(m.root[3 * tm], m.root[3 * tm + 1], m.root[3 * tm + 2]);
      Vector3d transl = Rcw * (root - C);
      transl += Vector3d(rng.Normal(0, options.root_sigma_m), rng.Normal(0, options.root_sigma_m),
                         rng.Normal(0, options.root_depth_sigma_m));
      if (plan.outlier[t]) {
        for (int k = 0; k < 4; ++k) {
          const int j = rng.UniformInt(0, 21);
          R[j] = R[j] * Rot(RandomAxis(&rng), options.outlier_rotation_deg * kDeg);
        }
        transl += options.outlier_root_m * RandomAxis(&rng);
      }
      if (plan.swapped[t]) {
        for (int k = 0; k < 15; ++k) {
          const Matrix3d l = R[22 + k], r = R[37 + k];
          R[22 + k] = MirrorRotation(r);
          R[37 + k] = MirrorRotation(l);
        }
      }
      // SMPL-X: jaw and eyes at rest.
      for (int j = 0; j < kSmplxJoints; ++j) {
        Matrix3d L = Matrix3d::Identity();
        if (j < 22) L = R[j];
        if (j >= 25) L = R[j - 3];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) local[9 * j + 3 * r + c] = L(r, c);
      }
      const std::vector<double>& offsets = obs.people[p].rest_offsets;
      core::ForwardKinematicsMatrices(smplx.parents, 1, local.data(), offsets.data(), zero_root,
                                      pos.data(), globals.data());
      SynthDetection d;
      d.frame = t;
      d.person = p;
      d.rotations.assign(local.begin(), local.end());
      d.global_rotations.assign(globals.begin(), globals.end());
      d.joints.assign(pos.begin(), pos.end());
      for (int k = 0; k < 3; ++k) d.transl[k] = transl[k];
      d.outlier = plan.outlier[t] != 0;
      obs.detections.push_back(std::move(d));
    }
    if (options.shuffle_detections) {
      // Fisher-Yates over this frame's detections.
      for (size_t i = obs.detections.size(); i > frame_begin + 1; --i) {
        const size_t j = frame_begin + static_cast<size_t>(shuffle_rng.UniformInt(
                                           0, static_cast<int>(i - frame_begin) - 1));
        std::swap(obs.detections[i - 1], obs.detections[j]);
      }
    }
  }
  return obs;
}

}  // namespace dsag::synth
