// One actor track in double precision, with the frame bookkeeping every
// refinement method shares: which frames are usable, how they group into
// segments across short gaps, gap filling for initial values, and writing a
// result back into an ActorMotion (6D, root, FK joints, valid).
#pragma once

#include <cstdint>
#include <vector>

#include "core/sequence.h"
#include "core/skeleton.h"

namespace dsag::refine {

struct TrackData {
  int64_t num_frames = 0;
  int num_joints = 0;
  std::vector<double> rotations;  // T*J*9 local rotations, row-major.
  std::vector<double> root;       // T*3.
  std::vector<double> joints;     // T*J*3 observed positions (FK of the rotations if absent).
  std::vector<double> offsets;    // J*3 rest offsets.
  std::vector<uint8_t> usable;    // T: marked valid and every value finite and well formed.
  std::vector<uint8_t> finite;    // T: every value finite and well formed (valid or not).
  int64_t unusable_frames = 0;    // Marked valid but not finite or degenerate.
};

// Reads and checks an actor against the skeleton. Throws InputError (source
// "actor") naming the field whose size does not match T (= valid.size()) and
// J, and for missing rotations or rest offsets. Non-finite values are not an
// error: their frames are not usable.
TrackData PrepareTrack(const core::Skeleton& skeleton, const core::ActorMotion& motion);

// Frames [begin, end) holding usable frames whose interior gaps are at most
// max_gap frames long; begin and end frames are usable.
struct Segment {
  int64_t begin = 0;
  int64_t end = 0;
  int64_t size() const { return end - begin; }
};
std::vector<Segment> FindSegments(const std::vector<uint8_t>& usable, int max_gap);

// Fills unusable frames of a segment in place: rotations (stride 9 per frame
// for one joint, T frames) by slerp between the nearest usable frames.
void FillRotationGaps(double* rotations, int64_t stride, const Segment& segment,
                      const std::vector<uint8_t>& usable);
// Same for d plain values per frame (stride per frame), linearly.
void FillValueGaps(double* values, int64_t stride, int d, const Segment& segment,
                   const std::vector<uint8_t>& usable);

// Writes rotations (T*J*9) and root (T*3) into `motion`: 6D, root, joints by
// FK with the track's rest offsets, and valid = 1 exactly inside the
// segments. Frames outside every segment keep their own values when finite,
// else take those of the nearest frame that has values (identity and zero if
// none does), so the output is always finite.
void WriteTrack(const core::Skeleton& skeleton, const TrackData& track,
                const std::vector<Segment>& segments, std::vector<double> rotations,
                std::vector<double> root, core::ActorMotion* motion);

}  // namespace dsag::refine
