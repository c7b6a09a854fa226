// Time resampling of sequences: T_in frames -> T_out frames of frame-major
// arrays. Plain values (positions, root, anything) use linear or cubic
// convolution interpolation; rotations use quaternion slerp or squad, or
// interpolate the 6D values and re-orthonormalise them by Gram-Schmidt.
//
// Output frame i samples the input at the source position of PyTorch's
// F.interpolate on the time axis (aten area_pixel_compute_source_index):
//   align_corners = false: s = (i + 0.5) * T_in / T_out - 0.5, the frames
//     seen as cells of equal duration (PyTorch's default). For linear and
//     rotation interpolation s < 0 becomes 0, as in PyTorch's linear mode.
//   align_corners = true: s = i * (T_in - 1) / (T_out - 1), first and last
//     frames coincide (s = 0 when T_out = 1).
// Samples outside [0, T_in - 1] are clamped to the end frames (cubic
// convolution reads its four neighbours with clamped indices), so nothing is
// extrapolated. T_out == T_in returns the input unchanged, bit for bit.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/sequence.h"

namespace dsag::core {

enum class ValueInterpolation {
  kLinear,
  kCubic,  // Cubic convolution (Keys) with parameter cubic_a; PyTorch's "bicubic" on one axis.
};

enum class RotationInterpolation {
  kSlerp,       // Quaternion slerp between the two neighbouring frames, shortest arc.
  kSquad,       // Shoemake's squad: C1-smooth through the input frames.
  kSixdLinear,  // Linear interpolation of the 6D values, then Gram-Schmidt.
  kSixdCubic,   // Cubic convolution of the 6D values, then Gram-Schmidt.
};

struct ResampleOptions {
  // Positions, root translation and any other plain values.
  ValueInterpolation values = ValueInterpolation::kLinear;
  // Local joint rotations.
  RotationInterpolation rotations = RotationInterpolation::kSlerp;
  // Sampling grid, as in PyTorch's F.interpolate (false is its default).
  bool align_corners = false;
  // Cubic convolution parameter: -0.75 is PyTorch's (and OpenCV's) bicubic;
  // -0.5 is Catmull-Rom, the only value exact on ramps and quadratics.
  double cubic_a = -0.75;

  // Empty when sound, else the reason.
  std::string Check() const;

  // The upsampling DSAG applies to generated sequences (PROTOCOL.md §3):
  // PyTorch bicubic on the time axis, align_corners false.
  static ResampleOptions DsagUpsampling();
};

// Source position, in input frames, of output frame i (see above); for
// `clamp_negative` a negative position becomes 0 (linear rule).
double SourceFrame(int64_t i, int64_t t_in, int64_t t_out, bool align_corners, bool clamp_negative);

// Resamples t_in frames of d values (in: t_in*d) to t_out frames (out:
// t_out*d, must not alias in). Throws UsageError when t_in < 1, t_out < 0,
// d < 0 or the options are invalid.
void ResampleValues(const double* in, int64_t t_in, int64_t d, int64_t t_out,
                    const ResampleOptions& options, double* out);
void ResampleValues(const float* in, int64_t t_in, int64_t d, int64_t t_out,
                    const ResampleOptions& options, float* out);

// Resamples t_in frames of n rotations in our 6D layout (in: t_in*n*6) to
// t_out frames (out: t_out*n*6), by options.rotations. Every output is
// orthonormal (the first two columns of a rotation) unless t_out == t_in,
// which copies. Returns how many input 6D rotations were degenerate (see
// SixdToRotationMatrix); they take the fallback rotation.
int64_t ResampleRotations6d(const double* in, int64_t t_in, int64_t n, int64_t t_out,
                            const ResampleOptions& options, double* out);
int64_t ResampleRotations6d(const float* in, int64_t t_in, int64_t n, int64_t t_out,
                            const ResampleOptions& options, float* out);

// Resamples every per-frame array of an actor with J joints from t_in to
// t_out frames: rotations_6d (if present) by options.rotations, root and
// joints by options.values; an output frame is valid when the input frames
// that the linear rule weighs (one, or the two around its source position)
// are; rest offsets are copied. Throws
// InputError (source "actor") naming the field whose size does not match.
ActorMotion ResampleActor(const ActorMotion& actor, int num_joints, int64_t t_in, int64_t t_out,
                          const ResampleOptions& options);

// Resamples every actor of a sequence to t_out frames; fps is scaled by
// t_out / num_frames so the duration is kept.
Sequence ResampleSequence(const Sequence& sequence, int num_joints, int64_t t_out,
                          const ResampleOptions& options);

}  // namespace dsag::core
