#include "refine/single_axis.h"

#include <cmath>

#include <Eigen/Eigenvalues>

#include "core/rotation.h"

namespace dsag::refine {

std::vector<std::array<int, 3>> FingerChains(const core::Skeleton& skeleton) {
  const int J = skeleton.num_joints();
  std::vector<uint8_t> is_hand(J, 0);
  for (int j : skeleton.hand_joints)
    if (j >= 0 && j < J) is_hand[j] = 1;
  // The only hand-joint child of j, or -1 when it has none or several.
  auto only_hand_child = [&](int j) {
    int child = -1;
    for (int c = 0; c < J; ++c) {
      if (skeleton.parents[c] != j || !is_hand[c]) continue;
      if (child >= 0) return -1;
      child = c;
    }
    return child;
  };
  std::vector<std::array<int, 3>> chains;
  for (int wrist : {skeleton.left_wrist, skeleton.right_wrist}) {
    if (wrist < 0) continue;
    for (int first = 0; first < J; ++first) {
      if (!is_hand[first] || skeleton.parents[first] != wrist) continue;
      const int second = only_hand_child(first);
      if (second < 0) continue;
      const int third = only_hand_child(second);
      if (third < 0) continue;
      // A fourth hand joint below would make this no three-joint finger.
      bool has_child = false;
      for (int c = 0; c < J; ++c) has_child = has_child || skeleton.parents[c] == third;
      if (!has_child) chains.push_back({first, second, third});
    }
  }
  return chains;
}

double BestAngleAbout(const double* R, const Eigen::Vector3d& a) {
  const double K[9] = {0, -a[2], a[1], a[2], 0, -a[0], -a[1], a[0], 0};
  double K2[9];
  core::MultiplyRotations(K, K, K2);
  double b = 0, c = 0;
  for (int i = 0; i < 9; ++i) {
    b += R[i] * K[i];
    c += R[i] * K2[i];
  }
  return std::atan2(b, -c);
}

SingleAxisFit FitSingleAxis(const double* rotations, int64_t num_frames, int64_t stride,
                            const uint8_t* used) {
  SingleAxisFit fit;
  fit.angles.assign(num_frames, 0.0);
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int64_t t = 0; t < num_frames; ++t) {
    if (used != nullptr && !used[t]) continue;
    Eigen::Vector3d w;
    core::RotationMatrixToAngleAxis(rotations + stride * t, w.data());
    scatter += w * w.transpose();
    sum += w;
    ++fit.frames;
  }
  if (fit.frames == 0) return fit;
  if (scatter.trace() > 1e-20) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
    fit.axis = eig.eigenvectors().col(2).normalized();  // Largest eigenvalue last.
    if (fit.axis.dot(sum) < 0) fit.axis = -fit.axis;
  }
  double off = 0;
  for (int64_t t = 0; t < num_frames; ++t) {
    if (used != nullptr && !used[t]) continue;
    const double* R = rotations + stride * t;
    const double theta = BestAngleAbout(R, fit.axis);
    fit.angles[t] = theta;
    const Eigen::Matrix3d model =
        core::AngleAxisToRotationMatrix(Eigen::Vector3d(fit.axis * theta));
    Eigen::Matrix3d Rm;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) Rm(i, j) = R[3 * i + j];
    off += core::GeodesicAngle(Rm, model);
  }
  fit.mean_off_axis_rad = off / static_cast<double>(fit.frames);
  return fit;
}

}  // namespace dsag::refine
