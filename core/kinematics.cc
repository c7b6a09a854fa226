#include "core/kinematics.h"

#include <atomic>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/error.h"

namespace dsag::core {
namespace {

// Frames per task: enough work per task to amortise the scheduling while
// still spreading short sequences over cores.
constexpr int64_t kFramesPerTask = 16;

template <typename S>
bool AllFinite(const S* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// The shared body of the batched versions. Local rotations come from
// `load_local(frame, joint, out9)`, which returns false for a degenerate 6D.
// Everything is computed in double whatever S is, then stored as S.
template <typename S, typename LoadLocal>
int64_t BatchedFk(const std::vector<int>& parents, int64_t num_frames, const S* offsets,
                  const S* root, S* joints, S* global_rotations, LoadLocal load_local) {
  CheckForwardKinematicsSkeleton(parents);
  if (num_frames < 0) throw UsageError("forward kinematics: negative frame count");
  const int J = static_cast<int>(parents.size());
  std::vector<double> off(offsets, offsets + 3 * J);
  std::atomic<int64_t> degenerate{0};
  tbb::parallel_for(tbb::blocked_range<int64_t>(0, num_frames, kFramesPerTask),
                    [&](const tbb::blocked_range<int64_t>& range) {
                      std::vector<double> local(9 * J), global(9 * J), pos(3 * J);
                      int64_t bad = 0;
                      for (int64_t t = range.begin(); t != range.end(); ++t) {
                        for (int j = 0; j < J; ++j)
                          if (!load_local(t, j, &local[9 * j])) ++bad;
                        const double r[3] = {static_cast<double>(root[3 * t]),
                                             static_cast<double>(root[3 * t + 1]),
                                             static_cast<double>(root[3 * t + 2])};
                        ForwardKinematics(parents.data(), J, local.data(), off.data(), r,
                                          global.data(), pos.data());
                        S* out = joints + 3 * J * t;
                        for (int k = 0; k < 3 * J; ++k) out[k] = static_cast<S>(pos[k]);
                        if (global_rotations != nullptr) {
                          S* g = global_rotations + 9 * J * t;
                          for (int k = 0; k < 9 * J; ++k) g[k] = static_cast<S>(global[k]);
                        }
                      }
                      degenerate += bad;
                    });
  return degenerate.load();
}

template <typename S>
int64_t FkSixdImpl(const std::vector<int>& parents, int64_t num_frames, const S* sixd,
                   const S* offsets, const S* root, S* joints, S* global_rotations) {
  const int64_t J = static_cast<int64_t>(parents.size());
  return BatchedFk(parents, num_frames, offsets, root, joints, global_rotations,
                   [&](int64_t t, int j, double* R) {
                     const S* src = sixd + 6 * (J * t + j);
                     double d[6];
                     for (int k = 0; k < 6; ++k) d[k] = static_cast<double>(src[k]);
                     return SixdToRotationMatrix(d, R);
                   });
}

template <typename S>
void FkMatricesImpl(const std::vector<int>& parents, int64_t num_frames, const S* rotations,
                    const S* offsets, const S* root, S* joints, S* global_rotations) {
  const int64_t J = static_cast<int64_t>(parents.size());
  BatchedFk(parents, num_frames, offsets, root, joints, global_rotations,
            [&](int64_t t, int j, double* R) {
              const S* src = rotations + 9 * (J * t + j);
              for (int k = 0; k < 9; ++k) R[k] = static_cast<double>(src[k]);
              return true;
            });
}

template <typename S>
std::vector<double> RestOffsetsImpl(const Skeleton& skeleton, int64_t num_frames, const S* joints,
                                    const S* global_rotations, const uint8_t* valid,
                                    const RestOffsetsOptions& options) {
  const std::string reason = options.Check();
  if (!reason.empty()) throw UsageError("RestOffsetsOptions: " + reason);
  const std::string skeleton_problem = CheckSkeleton(skeleton);
  if (!skeleton_problem.empty()) throw InputError("rest offsets", "skeleton", skeleton_problem);
  if (num_frames < 0) throw UsageError("rest offsets: negative frame count");
  const int J = skeleton.num_joints();
  std::vector<double> sum(3 * J, 0.0);
  std::vector<int64_t> count(J, 0);
  for (int64_t t = 0; t < num_frames; ++t) {
    if (valid != nullptr && !valid[t]) continue;
    const S* x = joints + 3 * J * t;
    const S* G = global_rotations + 9 * J * t;
    for (int j = 1; j < J; ++j) {
      const int p = skeleton.parents[j];
      if (!AllFinite(x + 3 * j, 3) || !AllFinite(x + 3 * p, 3) || !AllFinite(G + 9 * p, 9))
        continue;
      double d[3];
      for (int k = 0; k < 3; ++k)
        d[k] = static_cast<double>(x[3 * j + k]) - static_cast<double>(x[3 * p + k]);
      const S* Gp = G + 9 * p;
      // G_parent^T d: column k of G_parent dotted with d.
      for (int k = 0; k < 3; ++k)
        sum[3 * j + k] += Gp[k] * d[0] + Gp[3 + k] * d[1] + Gp[6 + k] * d[2];
      ++count[j];
    }
  }
  std::vector<double> offsets(3 * J, 0.0);
  for (int j = 1; j < J; ++j) {
    if (count[j] < options.min_frames)
      throw InputError("rest offsets", "joint '" + skeleton.names[j] + "'",
                       "expected at least " + std::to_string(options.min_frames) +
                           " valid frames with finite values, found " + std::to_string(count[j]));
    for (int k = 0; k < 3; ++k) offsets[3 * j + k] = sum[3 * j + k] / count[j];
  }
  if (options.symmetrize) SymmetrizeBoneLengths(skeleton, offsets.data());
  return offsets;
}

}  // namespace

void CheckForwardKinematicsSkeleton(const std::vector<int>& parents) {
  if (parents.empty()) throw InputError("skeleton", "parents", "expected at least one joint");
  if (parents[0] != -1)
    throw InputError("skeleton", "parents",
                     "expected -1 for joint 0 (the root), found " + std::to_string(parents[0]));
  for (size_t j = 1; j < parents.size(); ++j)
    if (parents[j] < 0 || parents[j] >= static_cast<int>(j))
      throw InputError("skeleton", "parents",
                       "forward kinematics needs topologically ordered joints (parent < joint); "
                       "joint " +
                           std::to_string(j) + " has parent " + std::to_string(parents[j]));
}

int64_t ForwardKinematicsSixd(const std::vector<int>& parents, int64_t num_frames,
                              const float* rotations_6d, const float* offsets, const float* root,
                              float* joints, float* global_rotations) {
  return FkSixdImpl(parents, num_frames, rotations_6d, offsets, root, joints, global_rotations);
}

int64_t ForwardKinematicsSixd(const std::vector<int>& parents, int64_t num_frames,
                              const double* rotations_6d, const double* offsets, const double* root,
                              double* joints, double* global_rotations) {
  return FkSixdImpl(parents, num_frames, rotations_6d, offsets, root, joints, global_rotations);
}

void ForwardKinematicsMatrices(const std::vector<int>& parents, int64_t num_frames,
                               const float* rotations, const float* offsets, const float* root,
                               float* joints, float* global_rotations) {
  FkMatricesImpl(parents, num_frames, rotations, offsets, root, joints, global_rotations);
}

void ForwardKinematicsMatrices(const std::vector<int>& parents, int64_t num_frames,
                               const double* rotations, const double* offsets, const double* root,
                               double* joints, double* global_rotations) {
  FkMatricesImpl(parents, num_frames, rotations, offsets, root, joints, global_rotations);
}

std::string RestOffsetsOptions::Check() const {
  if (min_frames < 1) return "min_frames must be at least 1, found " + std::to_string(min_frames);
  return "";
}

std::vector<double> RestOffsetsFromPosedJoints(const Skeleton& skeleton, int64_t num_frames,
                                               const float* joints, const float* global_rotations,
                                               const uint8_t* valid,
                                               const RestOffsetsOptions& options) {
  return RestOffsetsImpl(skeleton, num_frames, joints, global_rotations, valid, options);
}

std::vector<double> RestOffsetsFromPosedJoints(const Skeleton& skeleton, int64_t num_frames,
                                               const double* joints, const double* global_rotations,
                                               const uint8_t* valid,
                                               const RestOffsetsOptions& options) {
  return RestOffsetsImpl(skeleton, num_frames, joints, global_rotations, valid, options);
}

void SymmetrizeBoneLengths(const Skeleton& skeleton, double* offsets) {
  const std::string left = "left_";
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const std::string& name = skeleton.names[j];
    if (name.compare(0, left.size(), left) != 0) continue;
    const int m = skeleton.Find("right_" + name.substr(left.size()));
    if (m < 0) continue;
    double* a = offsets + 3 * j;
    double* b = offsets + 3 * m;
    const double la = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    const double lb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    const double mean = 0.5 * (la + lb);
    // A zero-length bone has no direction to keep; leave it as it is.
    if (la > 0)
      for (int k = 0; k < 3; ++k) a[k] *= mean / la;
    if (lb > 0)
      for (int k = 0; k < 3; ++k) b[k] *= mean / lb;
  }
}

}  // namespace dsag::core
