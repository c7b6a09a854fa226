// A dataset's sequences as the DSAG generator reads them (PROTOCOL.md §6,
// DESIGN.md "DSAG representation"): T steps, every `stride`-th frame from
// the first (shorter sequences repeat their last step; the length counts
// the real ones), P actor slots (a one-actor sequence fills every slot with
// its actor), local 6D per stream, the trajectory (actor 1's root from its
// first step, the others relative to actor 1), root-relative wrists, the
// duration curve t/L. Plain C++: no libtorch.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/sequence.h"
#include "core/skeleton.h"
#include "model/dsag_config.h"

namespace dsag::model {

// Which skeleton joints each stream holds (the body stream's legs too).
struct StreamLayout {
  std::vector<int> body, hand;  // skeleton joint indices, in stream order
  std::vector<int> legs;        // indices into `body` (hips, knees, ankles, feet)
};
// body = skeleton.body_joints, hand = skeleton.hand_joints with a hand
// stream (config.hand_stream and the skeleton has fingers), else one stream
// over every joint.
StreamLayout LayoutFor(const core::Skeleton& skeleton, const DsagConfig& config);

// N sequences, each array sample-major. Without motion (has_motion()
// false), only the per-sequence facts are filled: offsets, viewpoint,
// start_root, label, length, leg, num_actors.
struct DsagData {
  int64_t n = 0;
  int frames = 0, actors = 0, joints = 0;
  StreamLayout layout;
  std::vector<float> body;       // n·T·P·Jb·6
  std::vector<float> hand;       // n·T·P·Jh·6 (empty without a hand stream)
  std::vector<float> offsets;    // n·P·J·3
  std::vector<float> root;       // n·T·3P
  std::vector<float> wrist;      // n·T·P·2·3
  std::vector<float> duration;   // n·T
  std::vector<float> viewpoint;  // n·6
  std::vector<float> start_root; // n·3: actor 1's root translation at the first frame
  std::vector<int> label;        // n
  std::vector<int> length;       // n, steps (1..T)
  std::vector<uint8_t> leg;      // n, 1 for the config's leg classes
  std::vector<int> num_actors;   // n, actors of the source sequence
  bool has_motion() const { return !duration.empty() || n == 0; }
};

// Where training sequences come from: read(i) for i in [0, count). Called
// from one thread at a time, not always the same one.
struct SequenceSource {
  int64_t count = 0;
  std::function<core::Sequence(int64_t)> read;
};
// A source over sequences held in memory (the source keeps them).
SequenceSource SourceOf(std::vector<core::Sequence> sequences);

// Bytes of one sequence's motion arrays in a DsagData.
size_t DsagMotionBytes(const core::Skeleton& skeleton, const DsagConfig& config);

// Converts `sequences` (all with `skeleton`'s joints and rotations). Throws
// InputError naming `source` and the sequence for one without rotations.
// `class_source_ids` maps labels to source ids (for the leg classes).
DsagData MakeDsagData(const std::vector<core::Sequence>& sequences, const core::Skeleton& skeleton,
                      const std::vector<int>& class_source_ids, const DsagConfig& config,
                      const std::string& source);

// One pass over `sequences`, reading one at a time: every sequence's facts,
// and its motion too when `with_motion` (the same arrays, bit for bit, as
// MakeDsagData of all of them).
DsagData ScanDsagData(const SequenceSource& sequences, const core::Skeleton& skeleton,
                      const std::vector<int>& class_source_ids, const DsagConfig& config,
                      const std::string& source, bool with_motion);

// The duration curve of a sequence of `length` steps out of T: t / length,
// 1 from the length on and at the last step (the release's
// get_variable_seq_rep).
std::vector<float> DurationCurve(int length, int frames);

// Steps a generated duration curve gives: how many values are below θ_s
// (at least 1).
int LengthFromCurve(const float* curve, int frames, double threshold);

}  // namespace dsag::model
