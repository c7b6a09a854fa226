// Baseline smoothers, for comparison with the refinement only: what users
// apply to per-frame estimates today. Savitzky-Golay (window 7, order 2 by
// default) and the One-Euro filter (Casiez et al., CHI 2012), on rotations
// and root translation.
//
// Rotations are filtered as unit quaternions made sign-continuous along the
// track (q and -q are the same rotation, and a filter must not average across
// a sign flip), component by component, then normalised. Gaps inside a
// segment are filled first (slerp, linear), as a user would.
#pragma once

#include <cstdint>
#include <vector>

#include "refine/options.h"
#include "refine/track.h"

namespace dsag::refine {

// Weights w (size `window`) such that sum_i w_i y_i is the value at sample
// `at` (0-based in the window) of the least-squares polynomial of `order`
// through the window's samples. With at = window / 2 these are the classic
// smoothing coefficients ([-2, 3, 6, 7, 6, 3, -2] / 21 for 7 and 2).
std::vector<double> SavitzkyGolayWeights(int window, int order, int at);

// Savitzky-Golay smoothing of n samples of d values (sample i at
// values + stride * i), in place. Samples within window / 2 of an end use the
// polynomial of the first or last full window (SciPy's mode "interp"); when
// n < window the window shrinks to n and the order to at most n - 1.
void SavitzkyGolaySmooth(double* values, int64_t n, int64_t stride, int d, int window, int order);

// One-Euro filter over n samples of d values at `fps`, in place, causal. The
// cutoff adapts to the norm of the d-vector's filtered derivative:
// cutoff = min_cutoff + beta * |dx|.
void OneEuroSmooth(double* values, int64_t n, int64_t stride, int d, double fps,
                   double min_cutoff_hz, double beta, double d_cutoff_hz);

enum class Baseline { kSavitzkyGolay, kOneEuro };

// Smooths every segment of a track: rotations (T*J*9, row-major) and root
// (T*3) in place, gaps filled first. Frames outside the segments are left as
// they are.
void SmoothSegments(Baseline baseline, const RefineOptions& options, double fps, int num_joints,
                    const std::vector<Segment>& segments, const std::vector<uint8_t>& usable,
                    std::vector<double>* rotations, std::vector<double>* root);

}  // namespace dsag::refine
