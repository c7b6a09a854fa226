// One canonicalisation of joint data for everything that looks at poses
// without knowing where they came from (render, import, the classifier and
// metrics): which world axis is up, and the units.
//
// Estimator outputs in camera coordinates have y down (action2motion,
// ExPose's camera frame), mocap is often z up, datasets are y up. The up
// axis is the signed world axis along which the head lies furthest above the
// feet, taken as the median over the valid frames of every actor.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/sequence.h"
#include "core/skeleton.h"

namespace dsag::core {

struct UpAxisGuess {
  std::string axis;     // "y", "-y", "z" or "-z" ("" when it cannot be told)
  double margin = 0.0;  // metres the winning axis leads the runner-up by
  int frames = 0;       // frames that voted
};

// The up axis of `sequence` (joints of `skeleton`, which needs a "head" and a
// left and right foot or ankle). Empty axis when the skeleton lacks them, no
// frame is valid, or the head is not clearly above the feet (margin under
// 0.2 m: e.g. a lying pose).
UpAxisGuess DetectUpAxis(const Skeleton& skeleton, const Sequence& sequence);

// The rotation (row-major 3x3, into R) that turns data whose up axis is
// `axis` ("y", "-y", "z" or "-z") to +y up by a turn about x (z up: x stays,
// y becomes -z, the AMASS convention to SMPL's). false for another axis.
bool RotationToYUp(const std::string& axis, double* R);

// The same from joints alone (every frame valid), e.g. a NumPy array's.
UpAxisGuess DetectUpAxis(const Skeleton& skeleton, const JointsView& joints);

// How spread out a pose is: the median over frames of the largest distance
// of a joint from the frame's mean joint, in the data's units (about 0.5-1
// for a person in metres).
double PoseSpread(const JointsView& joints);

// Metres per unit for a median pose spread: 1 (metres: up to 5), 0.01
// (centimetres: up to 250), 0.001 (millimetres: up to 25000); 0 when it is
// none of them.
double MetresPerUnitForSpread(double spread);

// Where a set's joints stand and how to bring them to metres with y up:
// every point p becomes scale · R · p.
struct Canonical {
  double scale = 1.0;  // metres per unit
  double rotation[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::string units = "m";     // "m" | "cm" | "mm"
  std::string up = "y";        // "y" | "-y" | "z" | "-z"
  // How each was settled: "given" (an option), "detected" (measured),
  // "assumed" (a dsag dataset is y up in metres by its schema; or an up axis
  // that could not be told: no head and feet, or none clearly above them).
  std::string units_how = "assumed", up_how = "assumed";
  double spread = 0;  // the median pose spread measured (0: not measured)

  bool IsIdentity() const { return scale == 1.0 && up == "y"; }
  // In place, `points` x y z triples.
  void Apply(float* xyz, size_t points) const;
};

// Decides the canonical frame of `n` sequences from up to 64 evenly spaced
// ones (`sample(i, buffer)` gives sequence i's joints): `up` is
// "auto|y|-y|z|-z", `units` "auto|m|cm|mm"; "auto" measures (units first,
// then the up axis by a majority vote of DetectUpAxis on metres; y,
// "assumed", when no sampled sequence tells). UsageError for another option
// value; InputError naming `source` when the units cannot be told (give
// them).
Canonical DecideCanonical(const Skeleton& skeleton, int64_t n,
                          const std::function<JointsView(int64_t, std::vector<float>*)>& sample,
                          const std::string& up, const std::string& units, const std::string& source);

}  // namespace dsag::core
