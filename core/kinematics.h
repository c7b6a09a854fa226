// Forward kinematics (local rotations + rest offsets + root -> joint
// positions) and its inverse for the rest offsets (PROTOCOL.md §1).
//
// Frames: G_j = G_parent * L_j is joint j's global rotation and
// x_j = x_parent + G_parent * offset_j its position (column vectors,
// x_parent = R_local * x_child_offset). The root has x_0 = root + offset_0:
// offset_0 is added unrotated, as SMPL adds its rest pelvis; it is zero in the
// built-in templates and in offsets estimated here, where root is the pelvis
// position. Matrices are row-major 3x3 (rotation.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/rotation.h"
#include "core/skeleton.h"

namespace dsag::core {

// One frame of forward kinematics for J joints whose parents satisfy
// parents[j] < j (IsTopologicallyOrdered; not checked here, this is the hot
// path). local_rotations: J*9; offsets: J*3; root: 3; positions: J*3 out;
// global_rotations: J*9 out, or null, in which case a J*9 scratch buffer is
// allocated once per call (pass one to avoid it in a cost function). Works
// with ceres::Jet: only +, - and * on T.
template <typename T>
void ForwardKinematics(const int* parents, int J, const T* local_rotations, const T* offsets,
                       const T* root, T* global_rotations, T* positions) {
  std::vector<T> scratch;
  if (global_rotations == nullptr) {
    scratch.resize(static_cast<size_t>(J) * 9);
    global_rotations = scratch.data();
  }
  if (J <= 0) return;
  for (int k = 0; k < 9; ++k) global_rotations[k] = local_rotations[k];
  for (int k = 0; k < 3; ++k) positions[k] = root[k] + offsets[k];
  for (int j = 1; j < J; ++j) {
    const int p = parents[j];
    const T* Gp = global_rotations + 9 * p;
    MultiplyRotations(Gp, local_rotations + 9 * j, global_rotations + 9 * j);
    T d[3];
    RotatePoint(Gp, offsets + 3 * j, d);
    for (int k = 0; k < 3; ++k) positions[3 * j + k] = positions[3 * p + k] + d[k];
  }
}

// Throws InputError when the parents are not topologically ordered (forward
// kinematics needs every parent before its children).
void CheckForwardKinematicsSkeleton(const std::vector<int>& parents);

// Forward kinematics over T frames, frames in parallel (each frame is
// independent, so the result does not depend on the thread count).
// rotations_6d: T*J*6 in our 6D layout, Gram-Schmidt per joint; offsets: J*3
// (one rest skeleton for the sequence); root: T*3; joints: T*J*3 out;
// global_rotations: T*J*9 out or null. Returns how many 6D rotations were
// degenerate (replaced by a fallback, see SixdToRotationMatrix). Throws
// InputError when the parents are not topologically ordered.
int64_t ForwardKinematicsSixd(const std::vector<int>& parents, int64_t num_frames,
                              const float* rotations_6d, const float* offsets, const float* root,
                              float* joints, float* global_rotations = nullptr);
int64_t ForwardKinematicsSixd(const std::vector<int>& parents, int64_t num_frames,
                              const double* rotations_6d, const double* offsets, const double* root,
                              double* joints, double* global_rotations = nullptr);

// Same from local rotation matrices: rotations T*J*9 row-major.
void ForwardKinematicsMatrices(const std::vector<int>& parents, int64_t num_frames,
                               const float* rotations, const float* offsets, const float* root,
                               float* joints, float* global_rotations = nullptr);
void ForwardKinematicsMatrices(const std::vector<int>& parents, int64_t num_frames,
                               const double* rotations, const double* offsets, const double* root,
                               double* joints, double* global_rotations = nullptr);

struct RestOffsetsOptions {
  // Give each left/right pair of joints (names "left_*" and "right_*") the
  // mean of the two bone lengths, keeping each offset's direction; people
  // are close to symmetric and this halves the estimation noise.
  bool symmetrize = false;
  // A joint needs at least this many usable frames (valid and finite).
  int min_frames = 1;

  // Empty when sound, else the reason.
  std::string Check() const;
};

// Rest offsets from posed joints by inverting FK (PROTOCOL.md §1):
// offset_j = mean over valid frames of G_parent^T (x_j - x_parent), with
// offset_0 = 0 (the root translation is the pelvis position).
// joints: T*J*3; global_rotations: T*J*9 row-major; valid: T flags, or null
// for all valid. Frames whose values for a joint are not finite are skipped
// for that joint. Returns J*3. Throws InputError (source "rest offsets")
// naming the joint when one has fewer than options.min_frames usable frames,
// and UsageError for invalid options.
std::vector<double> RestOffsetsFromPosedJoints(const Skeleton& skeleton, int64_t num_frames,
                                               const float* joints, const float* global_rotations,
                                               const uint8_t* valid,
                                               const RestOffsetsOptions& options = {});
std::vector<double> RestOffsetsFromPosedJoints(const Skeleton& skeleton, int64_t num_frames,
                                               const double* joints, const double* global_rotations,
                                               const uint8_t* valid,
                                               const RestOffsetsOptions& options = {});

// Scales each left/right pair of offsets (by joint name) to the mean of the
// two lengths. offsets: J*3, in place.
void SymmetrizeBoneLengths(const Skeleton& skeleton, double* offsets);

}  // namespace dsag::core
