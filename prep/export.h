// dsag export: a dataset in the files other tools read (docs/FORMAT.md,
// "Export"). Reads the dataset one sequence at a time.
//
//   npz        one archive, what a NumPy user wants in one np.load: joints
//              (N, T, P, J, 3) float32 zero-padded past each length, valid
//              (N, T, P), lengths, labels, names, class names and ids, the
//              split columns, fps, the skeleton's names and parents
//   humanml3d  one (T, 22, 3) float32 .npy per actor-sequence (the 22 SMPL
//              body joints, HumanML3D's new_joints layout, metres, y up as
//              stored; no re-canonicalisation) plus index.csv
//   bvh        one BVH per actor-sequence for Blender / MotionBuilder: the
//              skeleton's hierarchy with the actor's rest offsets (metres),
//              the root's position and every joint's local rotation as
//              Zrotation Xrotation Yrotation (R = Rz Rx Ry, degrees, unwrapped
//              frame to frame); sets without rotations are refused
//   pyskl      the annotation pickle pyskl / mmaction2 skeleton pipelines read
//              (pickle.load): {"split": {"xsub_train": [...], "xsub_val": ...},
//              "annotations": [{"frame_dir", "label", "keypoint" (M, T, V, 3)
//              float32, "total_frames"}]}, V the dataset's joints or, with
//              --joints ntu25, NTU's 25 Kinect joints picked from the SMPL
//              joints (approximate: NtuFromSmplNames)
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/skeleton.h"
#include "formats/dataset.h"
#include "formats/split.h"

namespace dsag::prep {

struct ExportSelection {
  formats::SplitSelector split;    // empty name: every sequence
  std::vector<std::string> names;  // non-empty: only these (each must exist)
};

struct ExportReport {
  int64_t sequences = 0;
  int64_t frames = 0;
  int64_t files = 0;
  int64_t bytes = 0;
};

// The indices `selection` picks in `reader`'s dataset, in file order.
// InputError naming the file for a name it lacks or an empty selection.
std::vector<int64_t> SelectForExport(const formats::DatasetReader& reader,
                                     const ExportSelection& selection);

ExportReport ExportNpz(const std::string& in, const std::string& out,
                       const ExportSelection& selection);
// `out` is a folder (created; must be empty or absent).
ExportReport ExportHumanMl3d(const std::string& in, const std::string& out,
                             const ExportSelection& selection);
// The SMPL-family joint standing in for each of ntu25's joints, by name
// (docs/FORMAT.md, "Export"), for `skeleton`; InputError for ntu25 itself or a
// topology lacking them.
std::vector<int> NtuFromSmpl(const core::Skeleton& skeleton, const std::string& source);

// `joints`: "" (the dataset's) or "ntu25".
ExportReport ExportPyskl(const std::string& in, const std::string& out,
                         const ExportSelection& selection, const std::string& joints);

// `out` is a folder (created; must be empty or absent).
ExportReport ExportBvh(const std::string& in, const std::string& out,
                       const ExportSelection& selection);

}  // namespace dsag::prep
