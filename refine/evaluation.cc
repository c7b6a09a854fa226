#include "refine/evaluation.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/rotation.h"
#include "refine/single_axis.h"

namespace dsag::refine {
namespace {

constexpr double kRadToDeg = 57.29577951308232;

void CheckActor(const core::ActorMotion& a, int64_t T, int J, const char* source) {
  const size_t TJ = static_cast<size_t>(T) * J;
  if (a.joints.size() != TJ * 3)
    throw core::InputError(source, "joints",
                           "expected T*J*3 = " + std::to_string(TJ * 3) + " values, found " +
                               std::to_string(a.joints.size()));
  if (!a.rotations_6d.empty() && a.rotations_6d.size() != TJ * 6)
    throw core::InputError(source, "rotations_6d",
                           "expected T*J*6 = " + std::to_string(TJ * 6) + " values, found " +
                               std::to_string(a.rotations_6d.size()));
}

std::vector<double> Matrices(const core::ActorMotion& a, int64_t T, int J) {
  std::vector<double> R(static_cast<size_t>(T) * J * 9);
  std::vector<double> s(a.rotations_6d.begin(), a.rotations_6d.end());
  core::SixdToRotationMatrices(s.data(), static_cast<int64_t>(T) * J, R.data());
  return R;
}

}  // namespace

std::string EvaluationOptions::Check() const {
  if (!(min_finger_range_deg >= 0) || !std::isfinite(min_finger_range_deg))
    return "min_finger_range_deg must be finite and >= 0";
  return "";
}

MotionErrors CompareActor(const core::Skeleton& skeleton, const core::ActorMotion& estimate,
                          const core::ActorMotion& truth, const uint8_t* mask,
                          const EvaluationOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) throw core::UsageError("evaluation options: " + problem);
  const int J = skeleton.num_joints();
  const int64_t T = static_cast<int64_t>(truth.valid.size());
  if (estimate.valid.size() != truth.valid.size())
    throw core::InputError("estimate", "valid",
                           "expected " + std::to_string(T) + " frames like the truth, found " +
                               std::to_string(estimate.valid.size()));
  CheckActor(estimate, T, J, "estimate");
  CheckActor(truth, T, J, "truth");
  std::vector<uint8_t> used(T, 0);
  MotionErrors e;
  for (int64_t t = 0; t < T; ++t) {
    used[t] = estimate.valid[t] && truth.valid[t] && (mask == nullptr || mask[t]);
    e.frames += used[t];
  }
  if (e.frames == 0) return e;
  // Root-aligned positions.
  auto aligned = [&](const core::ActorMotion& a, int64_t t, int j, int k) {
    const size_t base = static_cast<size_t>(t) * J * 3;
    return static_cast<double>(a.joints[base + 3 * j + k]) - a.joints[base + k];
  };
  std::vector<uint8_t> is_hand(J, 0);
  for (const int j : skeleton.hand_joints)
    if (j >= 0 && j < J) is_hand[j] = 1;
  const int hands = static_cast<int>(std::count(is_hand.begin(), is_hand.end(), 1));
  double pos = 0, hand = 0;
  for (int64_t t = 0; t < T; ++t) {
    if (!used[t]) continue;
    for (int j = 0; j < J; ++j) {
      double d2 = 0;
      for (int k = 0; k < 3; ++k) {
        const double d = aligned(estimate, t, j, k) - aligned(truth, t, j, k);
        d2 += d * d;
      }
      pos += std::sqrt(d2);
      if (is_hand[j]) hand += std::sqrt(d2);
    }
  }
  e.mpjpe_mm = 1000 * pos / (static_cast<double>(e.frames) * J);
  if (hands < J)
    e.body_mpjpe_mm = 1000 * (pos - hand) / (static_cast<double>(e.frames) * (J - hands));
  if (hands > 0) e.hand_mpjpe_mm = 1000 * hand / (static_cast<double>(e.frames) * hands);
  double acc = 0;
  for (int64_t t = 1; t + 1 < T; ++t) {
    if (!used[t - 1] || !used[t] || !used[t + 1]) continue;
    ++e.accel_frames;
    for (int j = 0; j < J; ++j) {
      double d2 = 0;
      for (int k = 0; k < 3; ++k) {
        auto second = [&](const core::ActorMotion& a) {
          return aligned(a, t + 1, j, k) - 2 * aligned(a, t, j, k) + aligned(a, t - 1, j, k);
        };
        const double d = second(estimate) - second(truth);
        d2 += d * d;
      }
      acc += std::sqrt(d2);
    }
  }
  if (e.accel_frames > 0) e.accel_error_mm = 1000 * acc / (static_cast<double>(e.accel_frames) * J);

  const auto fingers = FingerChains(skeleton);
  if (fingers.empty() || estimate.rotations_6d.empty() || truth.rotations_6d.empty()) return e;
  const std::vector<double> Re = Matrices(estimate, T, J);
  const std::vector<double> Rt = Matrices(truth, T, J);
  double off = 0, axis = 0;
  for (const auto& chain : fingers)
    for (int j : chain) {
      const SingleAxisFit fe = FitSingleAxis(Re.data() + 9 * j, T, 9 * J, used.data());
      const SingleAxisFit ft = FitSingleAxis(Rt.data() + 9 * j, T, 9 * J, used.data());
      off += fe.mean_off_axis_rad;
      ++e.finger_joints;
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (int64_t t = 0; t < T; ++t)
        if (used[t]) {
          lo = std::min(lo, ft.angles[t]);
          hi = std::max(hi, ft.angles[t]);
        }
      if ((hi - lo) * kRadToDeg < options.min_finger_range_deg) continue;
      axis += std::acos(std::clamp(std::abs(fe.axis.dot(ft.axis)), 0.0, 1.0));
      ++e.hinge_joints;
    }
  e.finger_off_axis_deg = off / e.finger_joints * kRadToDeg;
  if (e.hinge_joints > 0) e.axis_error_deg = axis / e.hinge_joints * kRadToDeg;
  return e;
}

void ErrorAccumulator::Add(const MotionErrors& e) {
  if (e.frames > 0 && std::isfinite(e.mpjpe_mm)) {
    sum_.frames += e.frames;
    mpjpe_ += e.mpjpe_mm * e.frames;
    if (std::isfinite(e.body_mpjpe_mm)) body_ += e.body_mpjpe_mm * e.frames;
    if (std::isfinite(e.hand_mpjpe_mm)) {
      hand_ += e.hand_mpjpe_mm * e.frames;
      hand_frames_ += e.frames;
    }
  }
  if (e.accel_frames > 0 && std::isfinite(e.accel_error_mm)) {
    sum_.accel_frames += e.accel_frames;
    accel_ += e.accel_error_mm * e.accel_frames;
  }
  if (e.finger_joints > 0 && std::isfinite(e.finger_off_axis_deg)) {
    sum_.finger_joints += e.finger_joints;
    off_axis_ += e.finger_off_axis_deg * e.finger_joints;
  }
  if (e.hinge_joints > 0 && std::isfinite(e.axis_error_deg)) {
    sum_.hinge_joints += e.hinge_joints;
    axis_ += e.axis_error_deg * e.hinge_joints;
  }
}

MotionErrors ErrorAccumulator::Mean() const {
  MotionErrors m = sum_;
  if (sum_.frames > 0) m.mpjpe_mm = mpjpe_ / sum_.frames;
  if (sum_.frames > 0) m.body_mpjpe_mm = body_ / sum_.frames;
  if (hand_frames_ > 0) m.hand_mpjpe_mm = hand_ / hand_frames_;
  if (sum_.accel_frames > 0) m.accel_error_mm = accel_ / sum_.accel_frames;
  if (sum_.finger_joints > 0) m.finger_off_axis_deg = off_axis_ / sum_.finger_joints;
  if (sum_.hinge_joints > 0) m.axis_error_deg = axis_ / sum_.hinge_joints;
  return m;
}

}  // namespace dsag::refine
