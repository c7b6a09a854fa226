// File-level entry points of `dsag metrics mmd|fid|diversity`: load the
// arrays, check them against each other, compute. The command-line layer only
// parses flags and prints what these return.
#pragma once

#include <cstdint>
#include <string>

#include "metrics/diversity.h"
#include "metrics/frechet.h"
#include "metrics/mmd.h"

namespace dsag::metrics {

// The inputs of `metrics mmd`. Each side is a joints .npy ((N, T, D),
// (N, T, J, 3) or (N, T, P, J, 3)), an .npz holding such an array (`key`), or
// a dataset / generated set .h5 (with its split). Two plain .npy of one shape
// are compared as stored (float64, no preparation); anything else goes
// through formats::MotionSet and is brought to T frames by `length` (pad, the
// default, or resample) with P actor slots (`actor`), as `metrics score` does.
struct MmdFiles {
  std::string real;
  std::string generated;
  std::string real_labels;  // Optional .npy (N,) integers; both or neither.
  std::string generated_labels;
  int64_t num_classes = 0;  // > 0: labels must lie in [0, num_classes).
  std::string real_split;       // a dataset's split, e.g. "xsub:test" ("" = every sequence)
  std::string generated_split;  // the same for a generated .h5
  std::string real_lengths;     // optional .npy (N,) frame counts of a ragged .npy
  std::string generated_lengths;
  std::string key;           // .npz: the joints member ("": joints, or the only member)
  std::string key_generated;  // the same for the generated .npz ("": `key`)
  std::string actor = "all";  // "all" (every slot, one-actor sequences duplicated), "1", "2"
  std::string length;         // "" (pad when preparation is needed), "pad", "resample"
  int64_t frames = 0;         // T; 0: the generated set's longest
  bool by_class = false;      // break down by the labels the inputs carry (datasets, .npz)
};

// How the inputs were read, for the report.
struct MmdInputs {
  bool prepared = false;       // false: two .npy compared as stored
  std::string length_policy;   // pad_last / resample_linear when prepared
  std::string actor = "all";
  int actor_slots = 0;
  std::string real, generated;  // descriptions (path and split)
  std::string class_table;      // where class names came from ("" without labels)
  std::vector<std::string> class_names;  // index = label of the result
};

struct MmdRun {
  MmdResult result;
  MmdInputs inputs;
};

MmdRun MmdFromFiles(const MmdFiles& files, const MmdOptions& options);

struct FidFiles {
  std::string real;        // Ground truth: (N, D) features .npy, mu/sigma .npz or features .npz.
  std::string generated;   // Same.
  std::string save_stats;  // Optional: write the real set's mu/sigma here (never overwritten).
  std::string key;         // features .npz: the member ("": features, or the only member)
  std::string key_generated;  // the same for the generated .npz ("": `key`)
};

struct FidRun {
  GaussianStats real;
  GaussianStats generated;
  FrechetResult result;
  bool stats_only = false;  // No generated input: the real statistics were saved, no FID.
};

// Refuses an existing save_stats path before reading anything. Without
// `generated`, saves the real side's statistics only (needs save_stats).
FidRun FidFromFiles(const FidFiles& files, const FrechetOptions& options);

// Features (N, D) as an .npy, or as the member `key` of an .npz ("": features,
// or the only member); labels (N,) as an .npy, or ("") the .npz's labels.
DiversityResult DiversityFromFiles(const std::string& features, const std::string& labels,
                                   const DiversityOptions& options, const std::string& key = "");

}  // namespace dsag::metrics
