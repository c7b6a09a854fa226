// Batches of labelled motion as the classifier reads it.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "classifier/input.h"
#include "core/skeleton.h"
#include "formats/dataset.h"
#include "formats/motion_set.h"
#include "formats/split.h"

namespace dsag::classifier {

// Every accepted form of a labelled set (formats/motion_set.h).
using formats::MotionSet;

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
