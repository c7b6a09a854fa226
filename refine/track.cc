#include "refine/track.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "core/kinematics.h"
#include "core/rotation.h"

namespace dsag::refine {
namespace {

void CheckSize(size_t found, size_t expected, const char* field, const char* shape) {
  if (found != expected)
    throw core::InputError("actor", field,
                           std::string("expected ") + shape + " = " + std::to_string(expected) +
                               " values, found " + std::to_string(found));
}

template <typename V>
bool AllFinite(const V* v, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

Eigen::Quaterniond ToQuaternion(const double* R) {
  double q[4];
  core::RotationMatrixToQuaternion(R, q);
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
}

void FromQuaternion(const Eigen::Quaterniond& q, double* R) {
  const double v[4] = {q.w(), q.x(), q.y(), q.z()};
  core::QuaternionToRotationMatrix(v, R);
}

}  // namespace

TrackData PrepareTrack(const core::Skeleton& skeleton, const core::ActorMotion& motion) {
  TrackData t;
  const int J = skeleton.num_joints();
  const int64_t T = static_cast<int64_t>(motion.valid.size());
  t.num_frames = T;
  t.num_joints = J;
  const size_t TJ = static_cast<size_t>(T) * J;
  CheckSize(motion.rest_offsets.size(), static_cast<size_t>(J) * 3, "rest_offsets", "J*3");
  if (!AllFinite(motion.rest_offsets.data(), motion.rest_offsets.size()))
    throw core::InputError("actor", "rest_offsets", "expected finite values, found non-finite");
  CheckSize(motion.rotations_6d.size(), TJ * 6, "rotations_6d", "T*J*6");
  CheckSize(motion.root.size(), static_cast<size_t>(T) * 3, "root", "T*3");
  const bool has_joints = !motion.joints.empty();
  if (has_joints) CheckSize(motion.joints.size(), TJ * 3, "joints", "T*J*3 (or none)");

  t.offsets.assign(motion.rest_offsets.begin(), motion.rest_offsets.end());
  t.rotations.resize(TJ * 9);
  t.root.assign(motion.root.begin(), motion.root.end());
  t.finite.assign(T, 1);
  t.usable.assign(T, 0);
  for (int64_t f = 0; f < T; ++f) {
    bool ok = AllFinite(motion.root.data() + 3 * f, 3);
    for (int j = 0; j < J; ++j) {
      const float* s = motion.rotations_6d.data() + (static_cast<size_t>(f) * J + j) * 6;
      double d[6];
      for (int k = 0; k < 6; ++k) d[k] = s[k];
      ok = AllFinite(d, 6) && ok;
      // A degenerate 6D value (zero or parallel columns) is no rotation.
      ok = core::SixdToRotationMatrix(d,
                                      t.rotations.data() + (static_cast<size_t>(f) * J + j) * 9) &&
           ok;
    }
    if (has_joints)
      ok = AllFinite(motion.joints.data() + static_cast<size_t>(f) * J * 3, J * 3) && ok;
    t.finite[f] = ok;
    t.usable[f] = ok && motion.valid[f] != 0;
    if (!ok && motion.valid[f] != 0) ++t.unusable_frames;
  }
  if (has_joints) {
    t.joints.assign(motion.joints.begin(), motion.joints.end());
  } else {
    t.joints.resize(TJ * 3);
    core::ForwardKinematicsMatrices(skeleton.parents, T, t.rotations.data(), t.offsets.data(),
                                    t.root.data(), t.joints.data());
  }
  return t;
}

std::vector<Segment> FindSegments(const std::vector<uint8_t>& usable, int max_gap) {
  std::vector<Segment> out;
  const int64_t T = static_cast<int64_t>(usable.size());
  int64_t last = -1;
  for (int64_t f = 0; f < T; ++f) {
    if (!usable[f]) continue;
    if (last >= 0 && f - last - 1 <= max_gap) {
      out.back().end = f + 1;
    } else {
      out.push_back({f, f + 1});
    }
    last = f;
  }
  return out;
}

void FillRotationGaps(double* rotations, int64_t stride, const Segment& segment,
                      const std::vector<uint8_t>& usable) {
  int64_t prev = segment.begin;
  for (int64_t f = segment.begin + 1; f < segment.end; ++f) {
    if (usable[f]) {
      if (f - prev > 1) {
        const Eigen::Quaterniond a = ToQuaternion(rotations + stride * prev);
        const Eigen::Quaterniond b = ToQuaternion(rotations + stride * f);
        for (int64_t g = prev + 1; g < f; ++g)
          FromQuaternion(core::Slerp(a, b, double(g - prev) / double(f - prev)),
                         rotations + stride * g);
      }
      prev = f;
    }
  }
}

void FillValueGaps(double* values, int64_t stride, int d, const Segment& segment,
                   const std::vector<uint8_t>& usable) {
  int64_t prev = segment.begin;
  for (int64_t f = segment.begin + 1; f < segment.end; ++f) {
    if (usable[f]) {
      for (int64_t g = prev + 1; g < f; ++g) {
        const double s = double(g - prev) / double(f - prev);
        for (int k = 0; k < d; ++k)
          values[stride * g + k] = (1 - s) * values[stride * prev + k] + s * values[stride * f + k];
      }
      prev = f;
    }
  }
}

void WriteTrack(const core::Skeleton& skeleton, const TrackData& track,
                const std::vector<Segment>& segments, std::vector<double> rotations,
                std::vector<double> root, core::ActorMotion* motion) {
  const int64_t T = track.num_frames;
  const int J = track.num_joints;
  std::vector<uint8_t> inside(T, 0);
  for (const Segment& s : segments)
    for (int64_t f = s.begin; f < s.end; ++f) inside[f] = 1;
  std::vector<uint8_t> has(T);
  for (int64_t f = 0; f < T; ++f) has[f] = inside[f] || track.finite[f];
  // Frames without values hold the nearest frame that has some.
  for (int64_t f = 0; f < T; ++f) {
    if (has[f]) continue;
    int64_t src = -1;
    for (int64_t d = 1; d < T && src < 0; ++d) {
      if (f - d >= 0 && has[f - d])
        src = f - d;
      else if (f + d < T && has[f + d])
        src = f + d;
    }
    double* R = rotations.data() + static_cast<size_t>(f) * J * 9;
    double* x = root.data() + 3 * f;
    if (src >= 0) {
      std::copy_n(rotations.data() + static_cast<size_t>(src) * J * 9, J * 9, R);
      std::copy_n(root.data() + 3 * src, 3, x);
    } else {
      for (int j = 0; j < J; ++j)
        for (int k = 0; k < 9; ++k) R[9 * j + k] = (k % 4 == 0) ? 1.0 : 0.0;
      for (int k = 0; k < 3; ++k) x[k] = 0;
    }
  }
  const size_t TJ = static_cast<size_t>(T) * J;
  std::vector<double> joints(TJ * 3);
  core::ForwardKinematicsMatrices(skeleton.parents, T, rotations.data(), track.offsets.data(),
                                  root.data(), joints.data());
  std::vector<double> sixd(TJ * 6);
  core::RotationMatricesToSixd(rotations.data(), static_cast<int64_t>(TJ), sixd.data());
  motion->rotations_6d.assign(sixd.begin(), sixd.end());
  motion->root.assign(root.begin(), root.end());
  motion->joints.assign(joints.begin(), joints.end());
  motion->valid.assign(inside.begin(), inside.end());
}

}  // namespace dsag::refine
