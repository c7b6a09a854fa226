// Plain-array inputs of the metrics commands: motion sets, labels, features
// and saved Gaussian statistics, read from .npy / .npz (formats/npy.h) and
// checked before any metric sees them.
//
// Motion arrays may be (N, T, D), (N, T, J, 3) or (N, T, P, J, 3), float32 or
// float64, C or Fortran order; they are held as (N, T*D) float64 rows with
// D = J*3 or P*J*3 (C order, so frame-major). Every error is a
// core::InputError naming the file, the field and expected versus found; a
// non-finite value is reported with its index in the file's shape.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/sequence.h"
#include "formats/npy.h"
#include "metrics/frechet.h"
#include "metrics/mmd.h"

namespace dsag::metrics {

struct MotionArray {
  std::string source;
  std::vector<int64_t> shape;  // As stored in the file.
  int64_t n = 0;
  int64_t frames = 0;
  int64_t dim = 0;             // Values per frame.
  std::vector<double> values;  // n * frames * dim, C order.

  SequenceView View() const;
};

MotionArray MotionArrayFromNpy(const formats::NpyArray& array, const std::string& source);
MotionArray LoadMotionArray(const std::string& path);

// How sequences of different length are brought to the protocol's T
// (PROTOCOL.md §5); every report names the policy it used.
enum class LengthPolicy {
  kPadLast,   // Cut after T frames, or repeat the last frame up to T (the DSAG release).
  kResample,  // Linear resampling of the whole sequence to T frames.
};
const char* LengthPolicyName(LengthPolicy policy);

// Joints of dataset sequences as an (N, T, P*J*3) motion array in metres,
// frame-major, actor-major within a frame. With actors = 2 a one-actor
// sequence is duplicated into the second slot, as DSAG does; with actors = 1
// only the first actor is used. Frames where an actor is not valid keep their
// stored values. Throws InputError (naming `source` and the sequence) when a
// sequence has no joints of the expected size.
MotionArray MotionArrayFromSequences(const std::vector<core::Sequence>& sequences, int num_joints,
                                     int64_t frames, int actors, LengthPolicy policy,
                                     const std::string& source);

// Throws when T or the values per frame differ (J, P or the layout).
void CheckSameLayout(const MotionArray& real, const MotionArray& generated);

// Integer labels of shape (N,) (int32, int64 or uint8). Each must be >= 0 and,
// when num_classes > 0, < num_classes; expected_count < 0 skips the length check.
std::vector<int64_t> LabelsFromNpy(const formats::NpyArray& array, const std::string& source,
                                   int64_t expected_count, int64_t num_classes);
std::vector<int64_t> LoadLabels(const std::string& path, int64_t expected_count,
                                int64_t num_classes);

struct FeatureArray {
  std::string source;
  int64_t n = 0;
  int64_t dim = 0;
  std::vector<double> values;  // n * dim, C order.

  Eigen::Map<const RowMatrix> View() const;
};

// (N, D) float32 / float64, finite.
FeatureArray FeaturesFromNpy(const formats::NpyArray& array, const std::string& source);
FeatureArray LoadFeatures(const std::string& path);

// pytorch-fid's layout: an .npz with mu (D,) and sigma (D, D).
GaussianStats GaussianStatsFromNpz(const formats::NpzArchive& archive, const std::string& source);
// An .npz of statistics (mu, sigma), an .npz holding (N, D) features (member
// `key`; "": features, or the only member) or an .npy of features, told apart
// by content. A dataset .h5 or a joints array is refused with a message
// naming the commands that make features of it.
GaussianStats LoadGaussianStats(const std::string& path, const std::string& key = "");
// Features from an .npy, or from member `key` of an .npz (as above).
FeatureArray LoadFeaturesAny(const std::string& path, const std::string& key = "");
// Writes mu and sigma as float64 with np.savez_compressed's layout; an
// existing file is never overwritten (core::InputError).
void SaveGaussianStats(const std::string& path, const GaussianStats& stats);

}  // namespace dsag::metrics
