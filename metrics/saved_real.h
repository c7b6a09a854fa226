// The real side of `dsag metrics score` as the protocol needs it, and the
// .npz `--save-real` writes of it: the prepared joints of the scored classes,
// their classifier features, logits and targets, the class table, T, the
// actor layout, the length policy and the checksums (docs/METRICS.md), so a
// later score runs without the dataset and gives the same numbers.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "formats/npy.h"
#include "metrics/score.h"

namespace dsag::metrics {

using nlohmann::ordered_json;

// The real side as the protocol needs it, from a dataset/NumPy set or from a
// file --save-real wrote.
struct RealSide {
  std::string describe;
  std::vector<std::string> class_names;
  std::vector<int> class_source_ids;
  std::string table_from;
  std::string topology;  // "" when unknown
  ScoreSide side;
  ordered_json json;
  std::string saved_length;      // the saved side's length policy
  std::string saved_classifier;  // checksum of the classifier of saved features, "" none
  bool saved = false;
  bool has_features = false;
};

// True for an .npz --save-real wrote (it holds dsag_real_meta).
bool IsSavedReal(const std::string& path);

// InputError naming `path` and the member for anything but a sound file of
// format dsag-real-side version 1.
RealSide SavedRealFromNpz(const formats::NpzArchive& archive, const std::string& path);
RealSide ReadSavedReal(const std::string& path);

// Writes rows `rows` of r.side (with its features when present) to `path`;
// an existing path is an InputError, never overwritten.
void WriteSavedReal(const std::string& path, const RealSide& r, const ScoreOptions& options,
                    int actors, const std::string& classifier_checksum,
                    const std::vector<int64_t>& rows, const std::string& version);

}  // namespace dsag::metrics
