// Labelled motion as the classifier reads it, from a dataset file's split,
// one sequence at a time (the dataset is never held in memory), and the
// batches built from it.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "classifier/input.h"
#include "core/skeleton.h"
#include "formats/dataset.h"
#include "formats/split.h"

namespace dsag::classifier {

class MotionSet {
 public:
  // Sequences of `split` in `path` (kAll with an empty split name: every
  // sequence). InputError naming the file when the split selects none or a
  // sequence's label is outside the class table.
  MotionSet(const std::string& path, const formats::SplitSelector& split);

  const std::string& path() const { return path_; }
  int64_t size() const { return static_cast<int64_t>(indices_.size()); }
  int label(int64_t i) const { return labels_[i]; }
  const std::string& name(int64_t i) const;
  const core::Skeleton& skeleton() const { return reader_.skeleton(); }
  const std::vector<std::string>& class_names() const { return reader_.class_names(); }
  const std::vector<int>& class_source_ids() const { return reader_.class_source_ids(); }
  const formats::DatasetReader& reader() const { return reader_; }

  // Sequence i's joints (frames, actors, J, 3) into `buffer`; thread-safe.
  JointsView Joints(int64_t i, std::vector<float>* buffer) const;

  // A checksum of what the classifier sees (names, labels, frame counts of
  // the selected sequences, the class table and skeleton), stable across
  // files that differ only in provenance.
  std::string ContentChecksum() const;

 private:
  std::string path_;
  formats::DatasetReader reader_;
  std::vector<int64_t> indices_;
  std::vector<int> labels_;
};

struct Batch {
  torch::Tensor x;  // (B, 3, T, V, M) float32
  torch::Tensor y;  // (B,) int64: output-layer class, -1 when not a class of the network
};

// Builds the batch of `items` (indices into `set`) in parallel; each sample's
// augmentation comes from SampleKey(seed, epoch, item), so the batch is the
// same whatever the thread count. `class_of_label[label]` maps a dataset
// label to the network's output class (-1: none).
Batch MakeBatch(const MotionSet& set, const std::vector<int64_t>& items,
                const std::vector<int>& class_of_label, const InputTransform& transform,
                bool train, uint64_t seed, int64_t epoch);

}  // namespace dsag::classifier
