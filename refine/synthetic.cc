#include "refine/synthetic.h"

#include <array>
#include <cmath>
#include <random>
#include <string>

#include "core/error.h"
#include "core/kinematics.h"
#include "core/rest_template.h"
#include "core/rotation.h"
#include "refine/single_axis.h"

namespace dsag::refine {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180;

Eigen::Vector3d RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(n(rng), n(rng), n(rng));
  } while (v.norm() < 1e-6);
  return v.normalized();
}

void StoreRotation(const Eigen::Matrix3d& R, double* out) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out[3 * i + j] = R(i, j);
}

Eigen::Matrix3d LoadRotation(const double* in) {
  Eigen::Matrix3d R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = in[3 * i + j];
  return R;
}

core::ActorMotion ToMotion(const core::Skeleton& skeleton, int64_t T, const std::vector<double>& R,
                           const std::vector<double>& root, const std::vector<double>& offsets) {
  const int J = skeleton.num_joints();
  core::ActorMotion m;
  std::vector<double> sixd(static_cast<size_t>(T) * J * 6), joints(static_cast<size_t>(T) * J * 3);
  core::RotationMatricesToSixd(R.data(), static_cast<int64_t>(T) * J, sixd.data());
  core::ForwardKinematicsMatrices(skeleton.parents, T, R.data(), offsets.data(), root.data(),
                                  joints.data());
  m.rotations_6d.assign(sixd.begin(), sixd.end());
  m.root.assign(root.begin(), root.end());
  m.joints.assign(joints.begin(), joints.end());
  m.valid.assign(T, 1);
  m.rest_offsets.assign(offsets.begin(), offsets.end());
  return m;
}

}  // namespace

std::string SyntheticTrackOptions::Check() const {
  if (num_frames < 0) return "num_frames must be >= 0";
  if (!(fps > 0)) return "fps must be > 0";
  if (!(max_frequency_hz >= 0.2)) return "max_frequency_hz must be >= 0.2";
  for (double v : {body_amplitude_rad, finger_amplitude_rad, rotation_noise_deg, finger_noise_deg,
                   finger_twist_deg, root_noise_m, joint_noise_m, outlier_deg})
    if (!(v >= 0) || !std::isfinite(v)) return "amplitudes and noise levels must be >= 0";
  for (double v : {outlier_rate, drop_rate})
    if (!(v >= 0 && v <= 1)) return "rates must be in [0, 1]";
  if (gap_frames < 0) return "gap_frames must be >= 0";
  return "";
}

SyntheticTrack MakeSyntheticTrack(const core::Skeleton& skeleton, const SyntheticTrackOptions& o) {
  const std::string problem = o.Check();
  if (!problem.empty()) throw core::UsageError("synthetic track: " + problem);
  const std::vector<double> offsets = core::RestOffsets(skeleton);
  const int J = skeleton.num_joints();
  const int64_t T = o.num_frames;
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> uni(0, 1);
  auto range = [&](double lo, double hi) { return lo + (hi - lo) * uni(rng); };

  const auto fingers = FingerChains(skeleton);
  std::vector<int> finger_index(J, -1);   // Flat index into finger_axes.
  std::vector<double> finger_side(J, 1);  // +1 left hand, -1 right hand.
  SyntheticTrack out;
  for (size_t c = 0; c < fingers.size(); ++c)
    for (int i = 0; i < 3; ++i) {
      finger_index[fingers[c][i]] = static_cast<int>(3 * c + i);
      if (skeleton.parents[fingers[c][0]] == skeleton.right_wrist) finger_side[fingers[c][i]] = -1;
    }
  out.finger_axes.resize(3 * fingers.size());

  // Truth: each joint's motion is drawn once, then sampled per frame.
  struct Wave {
    Eigen::Vector3d axis;
    double amplitude, frequency, phase;
  };
  std::vector<Eigen::Vector3d> base(J), bones(J, Eigen::Vector3d::UnitX());
  std::vector<std::array<Wave, 2>> waves(J);
  std::vector<double> mid(J), amp(J), freq(J), phase(J);
  for (int j = 0; j < J; ++j) {
    if (finger_index[j] >= 0) {
      // Fingers flex about roughly the palm's z axis, each hinge a little
      // tilted but across its bone, as anatomical hinges are, with angles in
      // about [-0.1, 1.0] rad.
      const Eigen::Vector3d nominal(0, 0, finger_side[j]);
      Eigen::Vector3d a = nominal + 0.3 * RandomUnit(rng);
      const int flat = finger_index[j];
      const int bone_joint = flat % 3 == 2 ? j : fingers[flat / 3][flat % 3 + 1];
      const Eigen::Vector3d bone =
          Eigen::Vector3d(offsets[3 * bone_joint], offsets[3 * bone_joint + 1],
                          offsets[3 * bone_joint + 2])
              .normalized();
      a -= a.dot(bone) * bone;
      out.finger_axes[flat] = a.normalized();
      bones[j] = bone;
      amp[j] = range(0.3, 1.0) * o.finger_amplitude_rad;
      mid[j] = range(0.2, 0.5);
      freq[j] = range(0.2, o.max_frequency_hz);
      phase[j] = range(0, 2 * kPi);
      continue;
    }
    base[j] = j == 0 ? Eigen::Vector3d(Eigen::Vector3d::Zero())
                     : Eigen::Vector3d(0.2 * range(0, 1) * RandomUnit(rng));
    for (Wave& w : waves[j]) {
      w.axis = RandomUnit(rng);
      w.amplitude = range(0.3, 1.0) * o.body_amplitude_rad;
      w.frequency = range(0.2, o.max_frequency_hz);
      w.phase = range(0, 2 * kPi);
    }
  }
  const double root_phase = range(0, 2 * kPi);
  std::vector<double> R(static_cast<size_t>(T) * J * 9), root(static_cast<size_t>(T) * 3);
  for (int64_t t = 0; t < T; ++t) {
    const double s = static_cast<double>(t) / o.fps;
    for (int j = 0; j < J; ++j) {
      Eigen::Vector3d aa;
      if (finger_index[j] >= 0) {
        aa = out.finger_axes[finger_index[j]] *
             (mid[j] + amp[j] * std::sin(2 * kPi * freq[j] * s + phase[j]));
      } else {
        aa = base[j];
        for (const Wave& w : waves[j])
          aa += w.axis * w.amplitude * std::sin(2 * kPi * w.frequency * s + w.phase);
      }
      StoreRotation(core::AngleAxisToRotationMatrix(aa),
                    R.data() + (static_cast<size_t>(t) * J + j) * 9);
    }
    root[3 * t] = 0.3 * std::sin(2 * kPi * 0.15 * s + root_phase);
    root[3 * t + 1] = 0.95 + 0.03 * std::sin(2 * kPi * 0.8 * s);
    root[3 * t + 2] = 2.5 + 0.2 * std::sin(2 * kPi * 0.1 * s);
  }
  out.truth = ToMotion(skeleton, T, R, root, offsets);

  // Estimate.
  std::normal_distribution<double> normal(0, 1);
  const double body_sigma = o.rotation_noise_deg * kDegToRad;
  const double finger_sigma = o.finger_noise_deg * kDegToRad;
  std::vector<double> Ro = R, root_o = root;
  // The twist has its own stream, so that it leaves every other draw as is.
  std::mt19937 twist_rng(o.seed ^ 0x7457u);
  std::uniform_real_distribution<double> twist_uni(0, 1);
  std::vector<double> twist_rate(J), twist_phase(J);
  for (int j = 0; j < J; ++j) {
    twist_rate[j] = 0.2 + 0.6 * twist_uni(twist_rng);
    twist_phase[j] = 2 * kPi * twist_uni(twist_rng);
  }
  for (int64_t t = 0; t < T; ++t) {
    for (int j = 0; j < J; ++j) {
      double* Rj = Ro.data() + (static_cast<size_t>(t) * J + j) * 9;
      if (finger_index[j] >= 0 && o.finger_twist_deg > 0) {
        const double a = o.finger_twist_deg * kDegToRad *
                         std::sin(2 * kPi * twist_rate[j] * t / o.fps + twist_phase[j]);
        StoreRotation(
            LoadRotation(Rj) * core::AngleAxisToRotationMatrix(Eigen::Vector3d(bones[j] * a)), Rj);
      }
      const double sigma = finger_index[j] >= 0 ? finger_sigma : body_sigma;
      Eigen::Vector3d n(normal(rng), normal(rng), normal(rng));
      n *= sigma;
      if (finger_index[j] < 0 && uni(rng) < o.outlier_rate)
        n = RandomUnit(rng) * (o.outlier_deg * kDegToRad);
      StoreRotation(LoadRotation(Rj) * core::AngleAxisToRotationMatrix(n), Rj);
    }
    for (int k = 0; k < 3; ++k) root_o[3 * t + k] += o.root_noise_m * normal(rng);
  }
  out.observed = ToMotion(skeleton, T, Ro, root_o, offsets);
  for (float& x : out.observed.joints) x += static_cast<float>(o.joint_noise_m * normal(rng));
  for (int64_t t = 0; t < T; ++t) {
    if (uni(rng) < o.drop_rate) out.observed.valid[t] = 0;
    if (o.gap_start >= 0 && t >= o.gap_start && t < o.gap_start + o.gap_frames)
      out.observed.valid[t] = 0;
  }
  return out;
}

}  // namespace dsag::refine
