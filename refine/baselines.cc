#include "refine/baselines.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "core/error.h"
#include "core/rotation.h"

namespace dsag::refine {

std::vector<double> SavitzkyGolayWeights(int window, int order, int at) {
  if (window < 1 || order < 0 || order >= window || at < 0 || at >= window)
    throw core::UsageError("SavitzkyGolayWeights: need 0 <= order < window and 0 <= at < window");
  Eigen::MatrixXd A(window, order + 1);
  for (int i = 0; i < window; ++i) {
    double p = 1;
    for (int k = 0; k <= order; ++k) {
      A(i, k) = p;
      p *= (i - at);
    }
  }
  // The fitted polynomial's constant term is its value at `at`:
  // c = (A^T A)^-1 A^T y, value = c_0, so w = row 0 of the pseudo-inverse.
  const Eigen::MatrixXd pinv =
      A.colPivHouseholderQr().solve(Eigen::MatrixXd::Identity(window, window));
  std::vector<double> w(window);
  for (int i = 0; i < window; ++i) w[i] = pinv(0, i);
  return w;
}

void SavitzkyGolaySmooth(double* values, int64_t n, int64_t stride, int d, int window, int order) {
  if (n <= 1) return;
  const int w = static_cast<int>(std::min<int64_t>(window, n));
  const int o = std::min(order, w - 1);
  const int h = w / 2;
  std::vector<std::vector<double>> weights(w);
  for (int at = 0; at < w; ++at) weights[at] = SavitzkyGolayWeights(w, o, at);
  std::vector<double> out(static_cast<size_t>(n) * d);
  for (int64_t i = 0; i < n; ++i) {
    const int64_t start = std::clamp<int64_t>(i - h, 0, n - w);
    const std::vector<double>& wt = weights[i - start];
    for (int k = 0; k < d; ++k) {
      double s = 0;
      for (int m = 0; m < w; ++m) s += wt[m] * values[stride * (start + m) + k];
      out[static_cast<size_t>(i) * d + k] = s;
    }
  }
  for (int64_t i = 0; i < n; ++i)
    for (int k = 0; k < d; ++k) values[stride * i + k] = out[static_cast<size_t>(i) * d + k];
}

void OneEuroSmooth(double* values, int64_t n, int64_t stride, int d, double fps,
                   double min_cutoff_hz, double beta, double d_cutoff_hz) {
  if (n <= 1) return;
  constexpr double kPi = 3.14159265358979323846;
  const double te = 1.0 / fps;
  auto alpha = [&](double cutoff) {
    const double tau = 1.0 / (2 * kPi * cutoff);
    return 1.0 / (1.0 + tau / te);
  };
  const double a_d = alpha(d_cutoff_hz);
  std::vector<double> prev(values, values + d), dprev(d, 0.0), dx(d);
  for (int64_t i = 1; i < n; ++i) {
    double* x = values + stride * i;
    double norm2 = 0;
    for (int k = 0; k < d; ++k) {
      dx[k] = dprev[k] + a_d * ((x[k] - prev[k]) * fps - dprev[k]);
      norm2 += dx[k] * dx[k];
    }
    const double a = alpha(min_cutoff_hz + beta * std::sqrt(norm2));
    for (int k = 0; k < d; ++k) {
      x[k] = prev[k] + a * (x[k] - prev[k]);
      prev[k] = x[k];
      dprev[k] = dx[k];
    }
  }
}

void SmoothSegments(Baseline baseline, const RefineOptions& options, double fps, int num_joints,
                    const std::vector<Segment>& segments, const std::vector<uint8_t>& usable,
                    std::vector<double>* rotations, std::vector<double>* root) {
  const int J = num_joints;
  auto smooth = [&](double* v, int64_t n, int64_t stride, int d) {
    if (baseline == Baseline::kSavitzkyGolay)
      SavitzkyGolaySmooth(v, n, stride, d, options.savgol_window, options.savgol_order);
    else
      OneEuroSmooth(v, n, stride, d, fps, options.one_euro_min_cutoff_hz, options.one_euro_beta,
                    options.one_euro_d_cutoff_hz);
  };
  for (const Segment& s : segments) {
    const int64_t n = s.size();
    if (n < 2) continue;
    FillValueGaps(root->data(), 3, 3, s, usable);
    smooth(root->data() + 3 * s.begin, n, 3, 3);
    std::vector<double> q(static_cast<size_t>(n) * 4);
    for (int j = 0; j < J; ++j) {
      double* R = rotations->data() + 9 * j;
      const int64_t stride = 9 * static_cast<int64_t>(J);
      FillRotationGaps(R, stride, s, usable);
      for (int64_t i = 0; i < n; ++i) {
        double* qi = q.data() + 4 * i;
        core::RotationMatrixToQuaternion(R + stride * (s.begin + i), qi);
        if (i > 0) {
          const double* qp = qi - 4;
          if (qi[0] * qp[0] + qi[1] * qp[1] + qi[2] * qp[2] + qi[3] * qp[3] < 0)
            for (int k = 0; k < 4; ++k) qi[k] = -qi[k];
        }
      }
      smooth(q.data(), n, 4, 4);
      for (int64_t i = 0; i < n; ++i) {
        double* qi = q.data() + 4 * i;
        const double norm =
            std::sqrt(qi[0] * qi[0] + qi[1] * qi[1] + qi[2] * qi[2] + qi[3] * qi[3]);
        // A filtered quaternion cannot cancel to zero between sign-continuous
        // neighbours of unit length, but keep the input where it nearly does.
        if (norm > 1e-6) core::QuaternionToRotationMatrix(qi, R + stride * (s.begin + i));
      }
    }
  }
}

}  // namespace dsag::refine
