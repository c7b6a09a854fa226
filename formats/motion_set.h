// One reader for every form a labelled motion set arrives in, shared by the
// classifier (train, eval, features) and the metrics (score, mmd):
//
//   set.h5 [--split NAME[:train|test]]     a dataset or a generated set (schema v1)
//   joints.npy + labels.npy [+ lengths.npy] (N, T, J*3), (N, T, J, 3) or (N, T, P, J, 3)
//   set.npz holding joints, labels [, lengths] the same arrays in one file
//
// A dataset is read one sequence at a time (never held in memory); NumPy
// arrays are held as float32.
//
// Class-table policy (docs/METRICS.md): a dataset carries its class table;
// NumPy labels are integers 0..C-1 with no names until AdoptClassTable gives
// them the table of the set they are compared with (the real dataset, else
// the classifier). Classes of two tables are the same class when their
// source ids agree (names where an id is unknown).
//
// Skeleton: a dataset names its topology; for NumPy the topology is inferred
// from J (52 smplh52, 55 smplx55, 24 smpl24, 25 ntu25) unless SetSkeleton
// names one, and a J of none of those leaves the set without a skeleton (MMD
// can still score it; the classifier cannot).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/canonical.h"
#include "core/sequence.h"
#include "core/skeleton.h"
#include "formats/npy.h"
#include "formats/split.h"

namespace dsag::formats {

struct MotionSpec {
  std::string path;        // .h5 dataset, .npy joints or .npz
  SplitSelector split;     // datasets only; empty name: every sequence
  std::string labels;      // .npy (N,) integers, with a .npy joints file
  std::string lengths;     // optional .npy (N,) frame counts in [1, T]
  std::string role = "set";  // how messages name the set, e.g. "--generated"
  // .npz only: the member holding the joints ("": "joints", or the only
  // member of a one-array archive).
  std::string key;
  // Labels may be absent (.npy without `labels`, .npz without a labels
  // member): every sequence gets label 0 and has_labels() is false. For the
  // commands where labels only add a breakdown (metrics mmd).
  bool labels_optional = false;
};

// The file kinds MotionSpec::path may name, told apart by content.
enum class MotionFileKind { kDataset, kNpy, kNpz };
MotionFileKind DetectMotionFile(const std::string& path);

class MotionSet {
 public:
  // Sequences of `split` in the dataset at `path` (kAll with an empty split
  // name: every sequence). InputError naming the file when the split selects
  // none or a label is outside the class table.
  MotionSet(const std::string& path, const SplitSelector& split);
  ~MotionSet();
  MotionSet(MotionSet&&) noexcept;
  MotionSet& operator=(MotionSet&&) noexcept;

  // Any form above. InputError naming the file and field for anything else:
  // a split given for NumPy, labels missing or not one per sequence, a
  // negative label, lengths outside [1, T], a non-finite joint value.
  static MotionSet Open(const MotionSpec& spec);
  // An .npz already in memory (members joints, labels [, lengths]; `spec`
  // gives the joints key and whether labels may be absent).
  static MotionSet FromNpz(const NpzArchive& archive, const std::string& path,
                           const MotionSpec& spec = {});

  bool is_dataset() const;
  const std::string& path() const;
  // What the classifier's and the report's messages call it: the path, with
  // the split where one was given.
  std::string Describe() const;
  // "synth", "expose", "vibe", "generated" (dataset provenance) or "numpy".
  const std::string& source_kind() const;

  int64_t size() const;
  // False only for a NumPy set opened with labels_optional and no labels.
  bool has_labels() const;
  int label(int64_t i) const;
  const std::vector<int>& labels() const;
  const std::string& name(int64_t i) const;
  int frames(int64_t i) const;
  // The replication (1..R) of sequence i of a generated dataset written by
  // `dsag generate --replications R` (its `replication` column); 0 for every
  // other set (real data, NumPy arrays, a generated set of one replication).
  int generated_replication(int64_t i) const;
  // R of the above: the number of replications a generated set holds (1 for
  // every other set).
  int generated_replications() const;
  int max_frames() const;
  int actors() const;  // actor slots (P)
  int num_joints() const;

  bool has_skeleton() const;
  // InputError naming the file when the set has none (see above).
  const core::Skeleton& skeleton() const;
  // For NumPy sets: use this topology (its joint count must be J).
  void SetSkeleton(const core::Skeleton& skeleton);

  // Empty for NumPy sets until AdoptClassTable.
  const std::vector<std::string>& class_names() const;
  const std::vector<int>& class_source_ids() const;
  bool has_class_table() const;
  // NumPy sets: labels index `names` (of `from`, for messages); InputError
  // when a label is not below names.size(). UsageError for a dataset.
  void AdoptClassTable(const std::vector<std::string>& names, const std::vector<int>& source_ids,
                       const std::string& from);
  // 1 + the largest label (the class count a NumPy set implies).
  int num_label_values() const;

  // Every Joints() read from now on is brought to `canonical`'s frame
  // (metres, y up: core/canonical.h); identity by default.
  void SetCanonical(const core::Canonical& canonical);
  const core::Canonical& canonical() const;

  // Sequence i's joints (frames(i), its actors, J, 3): a dataset's sequence
  // has its own actor count; in a NumPy set a trailing actor slot that is
  // exactly zero in every frame of the sequence is absent (a one-actor
  // sequence in a two-actor array), otherwise every slot of actors() counts.
  // A dataset reads into `buffer`; NumPy sets point into their arrays (into
  // `buffer` when a slot is dropped or a canonical frame other than the
  // identity is set). Thread-safe.
  core::JointsView Joints(int64_t i, std::vector<float>* buffer) const;

  // A checksum of the content: datasets hash the names, labels and frame
  // counts of the selection with the class table and skeleton (stable across
  // files that differ only in provenance); NumPy sets hash shape, labels,
  // lengths and every value.
  std::string ContentChecksum() const;

 private:
  MotionSet();
  static MotionSet FromArrays(const NpyArray& joints, const NpyArray* labels,
                              const NpyArray* lengths, const std::string& path,
                              const std::string& joints_src, const std::string& labels_src,
                              const std::string& lengths_src);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The topology a joint count implies for NumPy arrays ("" when none).
std::string TopologyForJointCount(int joints);

}  // namespace dsag::formats
