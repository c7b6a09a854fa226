// The classifier's input: joints of one sequence, (T_src, P, J, 3) in metres,
// turned into CTR-GCN's (C = 3, T = window, V = J, M) sample the way
// Uason-Chen/CTR-GCN's data pipeline does (seq_transformation.py centring,
// feeders/tools.py valid_crop_resize and random_rot). No libtorch types: the
// same code serves training, evaluation, features and metrics.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "classifier/arch.h"
#include "core/sequence.h"
#include "core/skeleton.h"

namespace dsag::classifier {

struct InputTransform {
  int window = 64;          // T of the sample
  int num_person = 2;       // M; actors beyond it are dropped, missing ones zero
  int center_joint = 1;     // actor 1's joint the sample is centred on, at its first frame
  bool center = true;       // false: the joints as they are (an extractor that centres itself)
  // Training crop: a ratio drawn uniformly in [crop_min, crop_max] of the
  // frames, never below `window` frames (nor above all of them); evaluation
  // takes the centred crop_eval ratio. Then linear resize to `window`
  // (F.interpolate bilinear, align_corners=False, along time).
  double crop_min = 0.5, crop_max = 1.0, crop_eval = 0.95;
  // Instead of the crop ratios: `window` consecutive frames, unresized, as
  // action2motion samples its clips (a random start in training, the centred
  // window in evaluation); a sequence shorter than `window` is resized to it.
  bool consecutive = false;
  // Training rotation: angles uniform in ±rotation radians about x, y and z,
  // R = Rz·Ry·Rx as random_rot builds it; 0 turns it off.
  double rotation = 0.3;
  // Facing: before the training rotation, turn every frame about the up axis
  // (y) so that actor 1's left-from-right direction at its first frame (left
  // hip minus right hip plus left shoulder minus right shoulder, projected on
  // the ground plane) points along +x: the view normalisation of 2s-AGCN's
  // pre_normalization, about the vertical only. Estimator outputs are in
  // camera coordinates, so without it the same action seen from another
  // camera is another motion. CTR-GCN's own pipeline does not do it (false,
  // the default; an imported reference model keeps it off).
  bool face_front = false;
  // left_hip, right_hip, left_shoulder, right_shoulder (-1: the skeleton
  // lacks the joint; face_front needs all four).
  int facing_joints[4] = {-1, -1, -1, -1};
  // Hands from the wrist: every joint below a wrist (the fingers; ntu25's
  // hand, tip and thumb) is given relative to its wrist instead of to the
  // centre joint, so that the input's batch norm scales finger motion by its
  // own spread rather than by the arm's (a pinch and a fist differ by a few
  // centimetres at the same arm pose). Off: CTR-GCN's input.
  bool hands_from_wrist = false;
  // Per joint: the wrist it hangs from, -1 for the others (by name:
  // left_wrist / right_wrist, from the skeleton's parents).
  std::vector<int> wrist_of;

  // Whether the skeleton has what each switch needs (the joints above).
  bool CanFaceFront() const;
  bool CanHandsFromWrist() const;
  std::string Check() const;
};

// The transform for a skeleton: centred on spine_mid (ntu25) or spine1 (the
// SMPL family), CTR-GCN's joint 2 of NTU's 1-based Kinect order; the facing
// joints found by name, the wrists of the hand joints from the parents
// (face_front and hands_from_wrist stay off).
InputTransform DefaultTransform(const core::Skeleton& skeleton, int window, int num_person);

// The transform an architecture reads: CTR-GCN's DefaultTransform at the
// spec's window and persons; a2m-gru's action2motion input (the clip centred
// on the root joint of its first frame, as its dataset subtracts
// pose[0, 0], `window` consecutive frames).
InputTransform TransformForArch(const ArchSpec& spec, const core::Skeleton& skeleton);

using core::JointsView;

// Writes the (3, window, J, M) sample, C order, into `out` (3·window·J·M
// floats). `train` draws the crop and rotation from a generator seeded with
// `key` (so a sample's augmentation depends on (seed, epoch, index) only,
// never on threads); evaluation is deterministic and ignores `key`.
void BuildSample(const JointsView& joints, const InputTransform& transform, bool train,
                 uint64_t key, float* out);

// The face_front turn of `joints` (row-major 3x3 about y, into R): identity
// when face_front is off or actor 1's facing direction at frame 0 is
// degenerate (under 1 cm on the ground plane, e.g. a zero frame).
void FacingRotation(const JointsView& joints, const InputTransform& transform, double* R);

// A generator key for sample `index` in `epoch` of a run seeded with `seed`.
uint64_t SampleKey(uint64_t seed, int64_t epoch, int64_t index);

}  // namespace dsag::classifier
