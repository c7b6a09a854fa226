// What `dsag inspect` reports about a dataset file: counts per class and
// split, sequence lengths, frame rates, actors, rejects, provenance. Computed
// from the metadata alone (no per-frame data is read).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "formats/dataset.h"

namespace dsag::formats {

struct LengthStats {
  int64_t count = 0;
  int64_t min = 0, max = 0;
  double mean = 0, median = 0;
};

struct DatasetSummary {
  std::string path;
  std::string skeleton;  // Topology id, e.g. "smplh52".
  int num_joints = 0;
  int64_t num_sequences = 0;
  int64_t total_frames = 0;
  int max_actors = 0;
  bool has_rotations = false;
  core::Provenance provenance;
  LengthStats lengths;            // num_frames over sequences.
  std::map<double, int64_t> fps;  // Frame rate -> sequences.
  std::map<int, int64_t> actors;  // Actor count -> sequences.
  std::vector<std::string> class_names;
  std::vector<int> class_source_ids;
  std::vector<int64_t> per_class;  // Sequences per class.
  // Split name -> per class [train, test] counts.
  std::map<std::string, std::vector<std::array<int64_t, 2>>> splits;
  std::vector<std::string> columns;  // refine_* / filter_* column names.
  std::map<std::string, int64_t> rejects_by_reason;
  int64_t num_rejects = 0;
};

DatasetSummary Summarize(const DatasetReader& reader);

// Per split, the [train, test] totals over all classes.
std::map<std::string, std::array<int64_t, 2>> SplitTotals(const DatasetSummary& summary);
// A frame rate as a short text key: 30, 29.97 (not "30.000000").
std::string FpsKey(double fps);

// Human-readable multi-line text of a summary: the classes present (full
// names, per split train/test, a totals row) and a count of the empty ones.
std::string FormatSummary(const DatasetSummary& summary);

}  // namespace dsag::formats
