#include "core/resample.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/rotation.h"

namespace dsag::core {
namespace {

void CheckSizes(int64_t t_in, int64_t d, int64_t t_out, const ResampleOptions& options) {
  const std::string reason = options.Check();
  if (!reason.empty()) throw UsageError("ResampleOptions: " + reason);
  if (t_in < 1) throw UsageError("resample: need at least one input frame");
  if (t_out < 0 || d < 0) throw UsageError("resample: negative output frame or value count");
}

// Keys' cubic convolution weights for the samples at floor(s) - 1 .. + 2,
// t = s - floor(s), written as PyTorch's get_cubic_upsample_coefficients.
void CubicWeights(double t, double a, double w[4]) {
  auto near = [a](double x) { return ((a + 2) * x - (a + 3)) * x * x + 1; };       // |x| <= 1
  auto far = [a](double x) { return ((a * x - 5 * a) * x + 8 * a) * x - 4 * a; };  // 1 < |x| < 2
  w[0] = far(t + 1);
  w[1] = near(t);
  w[2] = near(1 - t);
  w[3] = far(2 - t);
}

// The two neighbours and the weight of the second one under the linear rule.
struct LinearTap {
  int64_t i0, i1;
  double lambda;
};

LinearTap LinearTapAt(int64_t i, int64_t t_in, int64_t t_out, bool align_corners) {
  const double s = SourceFrame(i, t_in, t_out, align_corners, /*clamp_negative=*/true);
  LinearTap tap;
  tap.i0 = std::min<int64_t>(static_cast<int64_t>(s), t_in - 1);
  tap.i1 = std::min<int64_t>(tap.i0 + 1, t_in - 1);
  tap.lambda = tap.i1 == tap.i0 ? 0.0 : s - static_cast<double>(tap.i0);
  return tap;
}

template <typename S>
void ResampleValuesImpl(const S* in, int64_t t_in, int64_t d, int64_t t_out,
                        const ResampleOptions& options, S* out) {
  CheckSizes(t_in, d, t_out, options);
  if (t_out == t_in) {
    std::copy(in, in + t_in * d, out);
    return;
  }
  for (int64_t i = 0; i < t_out; ++i) {
    S* dst = out + i * d;
    if (options.values == ValueInterpolation::kLinear) {
      const LinearTap tap = LinearTapAt(i, t_in, t_out, options.align_corners);
      const S* a = in + tap.i0 * d;
      const S* b = in + tap.i1 * d;
      for (int64_t k = 0; k < d; ++k)
        dst[k] = static_cast<S>((1.0 - tap.lambda) * a[k] + tap.lambda * b[k]);
    } else {
      const double s = SourceFrame(i, t_in, t_out, options.align_corners, false);
      const double f = std::floor(s);
      double w[4];
      CubicWeights(s - f, options.cubic_a, w);
      const S* rows[4];
      for (int m = 0; m < 4; ++m) {
        const int64_t idx = std::clamp<int64_t>(static_cast<int64_t>(f) - 1 + m, 0, t_in - 1);
        rows[m] = in + idx * d;
      }
      for (int64_t k = 0; k < d; ++k)
        dst[k] = static_cast<S>(w[0] * rows[0][k] + w[1] * rows[1][k] + w[2] * rows[2][k] +
                                w[3] * rows[3][k]);
    }
  }
}

template <typename S>
int64_t ResampleRotationsImpl(const S* in, int64_t t_in, int64_t n, int64_t t_out,
                              const ResampleOptions& options, S* out) {
  CheckSizes(t_in, n, t_out, options);
  if (t_out == t_in) {
    std::copy(in, in + t_in * n * 6, out);
    return 0;
  }
  int64_t degenerate = 0;
  const auto method = options.rotations;
  if (method == RotationInterpolation::kSixdLinear || method == RotationInterpolation::kSixdCubic) {
    // Gram-Schmidt of the input first, so that the interpolated values are
    // those of true rotations, whatever the input's scale.
    std::vector<double> clean(t_in * n * 6);
    for (int64_t r = 0; r < t_in * n; ++r) {
      double d[6], R[9];
      for (int k = 0; k < 6; ++k) d[k] = static_cast<double>(in[6 * r + k]);
      if (!SixdToRotationMatrix(d, R)) ++degenerate;
      RotationMatrixToSixd(R, &clean[6 * r]);
    }
    ResampleOptions values = options;
    values.values = method == RotationInterpolation::kSixdLinear ? ValueInterpolation::kLinear
                                                                 : ValueInterpolation::kCubic;
    std::vector<double> mixed(t_out * n * 6);
    ResampleValuesImpl(clean.data(), t_in, n * 6, t_out, values, mixed.data());
    for (int64_t r = 0; r < t_out * n; ++r) {
      double R[9], d[6];
      SixdToRotationMatrix(&mixed[6 * r], R);
      RotationMatrixToSixd(R, d);
      for (int k = 0; k < 6; ++k) out[6 * r + k] = static_cast<S>(d[k]);
    }
    return degenerate;
  }
  // Quaternions, frame-major, each joint's track kept in one hemisphere so
  // that squad's control points see the short way between frames.
  std::vector<Eigen::Quaterniond> q(t_in * n);
  for (int64_t t = 0; t < t_in; ++t) {
    for (int64_t j = 0; j < n; ++j) {
      Sixd d;
      for (int k = 0; k < 6; ++k) d[k] = static_cast<double>(in[6 * (t * n + j) + k]);
      bool ok = true;
      Eigen::Quaterniond r = RotationMatrixToQuaternion(SixdToRotationMatrix(d, &ok));
      if (!ok) ++degenerate;
      if (t > 0 && r.dot(q[(t - 1) * n + j]) < 0) r.coeffs() = -r.coeffs();
      q[t * n + j] = r;
    }
  }
  std::vector<Eigen::Quaterniond> control;
  if (method == RotationInterpolation::kSquad) {
    control.resize(t_in * n);
    for (int64_t t = 0; t < t_in; ++t) {
      const int64_t prev = std::max<int64_t>(t - 1, 0);
      const int64_t next = std::min<int64_t>(t + 1, t_in - 1);
      for (int64_t j = 0; j < n; ++j)
        control[t * n + j] = SquadControlPoint(q[prev * n + j], q[t * n + j], q[next * n + j]);
    }
  }
  for (int64_t i = 0; i < t_out; ++i) {
    const LinearTap tap = LinearTapAt(i, t_in, t_out, options.align_corners);
    for (int64_t j = 0; j < n; ++j) {
      const Eigen::Quaterniond& a = q[tap.i0 * n + j];
      const Eigen::Quaterniond& b = q[tap.i1 * n + j];
      const Eigen::Quaterniond r =
          method == RotationInterpolation::kSquad
              ? Squad(a, b, control[tap.i0 * n + j], control[tap.i1 * n + j], tap.lambda)
              : Slerp(a, b, tap.lambda);
      const Sixd d = RotationMatrixToSixd(QuaternionToRotationMatrix(r));
      for (int k = 0; k < 6; ++k) out[6 * (i * n + j) + k] = static_cast<S>(d[k]);
    }
  }
  return degenerate;
}

void CheckField(size_t found, size_t expected, const std::string& source,
                const std::string& field) {
  if (found != expected)
    throw InputError(
        source, field,
        "expected " + std::to_string(expected) + " values, found " + std::to_string(found));
}

ActorMotion ResampleActorFrom(const std::string& source, const ActorMotion& actor, int num_joints,
                              int64_t t_in, int64_t t_out, const ResampleOptions& options) {
  CheckSizes(t_in, num_joints, t_out, options);
  const size_t J = static_cast<size_t>(num_joints);
  const size_t T = static_cast<size_t>(t_in);
  if (!actor.rotations_6d.empty())
    CheckField(actor.rotations_6d.size(), T * J * 6, source, "rotations_6d");
  CheckField(actor.root.size(), T * 3, source, "root");
  if (!actor.joints.empty()) CheckField(actor.joints.size(), T * J * 3, source, "joints");
  if (!actor.valid.empty()) CheckField(actor.valid.size(), T, source, "valid");

  ActorMotion out;
  out.rest_offsets = actor.rest_offsets;
  if (!actor.rotations_6d.empty()) {
    out.rotations_6d.resize(t_out * J * 6);
    ResampleRotations6d(actor.rotations_6d.data(), t_in, num_joints, t_out, options,
                        out.rotations_6d.data());
  }
  out.root.resize(t_out * 3);
  ResampleValues(actor.root.data(), t_in, 3, t_out, options, out.root.data());
  if (!actor.joints.empty()) {
    out.joints.resize(t_out * J * 3);
    ResampleValues(actor.joints.data(), t_in, 3 * num_joints, t_out, options, out.joints.data());
  }
  if (!actor.valid.empty()) {
    out.valid.resize(t_out);
    if (t_out == t_in) {
      out.valid = actor.valid;
    } else {
      for (int64_t i = 0; i < t_out; ++i) {
        const LinearTap tap = LinearTapAt(i, t_in, t_out, options.align_corners);
        out.valid[i] = actor.valid[tap.i0] && (tap.lambda == 0 || actor.valid[tap.i1]) ? 1 : 0;
      }
    }
  }
  return out;
}

}  // namespace

std::string ResampleOptions::Check() const {
  if (!(cubic_a >= -2.0 && cubic_a <= 0.0))
    return "cubic_a must be in [-2, 0] (PyTorch -0.75, Catmull-Rom -0.5), found " +
           std::to_string(cubic_a);
  return "";
}

ResampleOptions ResampleOptions::DsagUpsampling() {
  ResampleOptions o;
  o.values = ValueInterpolation::kCubic;
  o.rotations = RotationInterpolation::kSixdCubic;
  o.align_corners = false;
  o.cubic_a = -0.75;
  return o;
}

double SourceFrame(int64_t i, int64_t t_in, int64_t t_out, bool align_corners,
                   bool clamp_negative) {
  if (align_corners) {
    if (t_out <= 1) return 0.0;
    return static_cast<double>(i) * static_cast<double>(t_in - 1) / static_cast<double>(t_out - 1);
  }
  const double s =
      (static_cast<double>(i) + 0.5) * static_cast<double>(t_in) / static_cast<double>(t_out) - 0.5;
  return clamp_negative && s < 0 ? 0.0 : s;
}

void ResampleValues(const double* in, int64_t t_in, int64_t d, int64_t t_out,
                    const ResampleOptions& options, double* out) {
  ResampleValuesImpl(in, t_in, d, t_out, options, out);
}

void ResampleValues(const float* in, int64_t t_in, int64_t d, int64_t t_out,
                    const ResampleOptions& options, float* out) {
  ResampleValuesImpl(in, t_in, d, t_out, options, out);
}

int64_t ResampleRotations6d(const double* in, int64_t t_in, int64_t n, int64_t t_out,
                            const ResampleOptions& options, double* out) {
  return ResampleRotationsImpl(in, t_in, n, t_out, options, out);
}

int64_t ResampleRotations6d(const float* in, int64_t t_in, int64_t n, int64_t t_out,
                            const ResampleOptions& options, float* out) {
  return ResampleRotationsImpl(in, t_in, n, t_out, options, out);
}

ActorMotion ResampleActor(const ActorMotion& actor, int num_joints, int64_t t_in, int64_t t_out,
                          const ResampleOptions& options) {
  return ResampleActorFrom("actor", actor, num_joints, t_in, t_out, options);
}

Sequence ResampleSequence(const Sequence& sequence, int num_joints, int64_t t_out,
                          const ResampleOptions& options) {
  if (sequence.num_frames < 1)
    throw InputError("sequence '" + sequence.name + "'", "num_frames",
                     "expected at least 1, found " + std::to_string(sequence.num_frames));
  if (t_out > std::numeric_limits<int>::max())
    throw UsageError("resample: " + std::to_string(t_out) + " frames do not fit a sequence");
  Sequence out = sequence;
  out.actors.clear();
  for (size_t p = 0; p < sequence.actors.size(); ++p)
    out.actors.push_back(
        ResampleActorFrom("sequence '" + sequence.name + "' actor " + std::to_string(p),
                          sequence.actors[p], num_joints, sequence.num_frames, t_out, options));
  out.fps = sequence.fps * static_cast<double>(t_out) / static_cast<double>(sequence.num_frames);
  out.num_frames = static_cast<int>(t_out);
  return out;
}

}  // namespace dsag::core
