// Body-model files (`--body-model`, PROTOCOL.md §1): an SMPL-X-, SMPL-H- or
// SMPL-style .npz with v_template (V,3), shapedirs (V,3,S), a dense
// J_regressor (K,V) and kintree_table (2,K), from which per-subject rest
// offsets follow: rest joints = J_regressor (v_template + shapedirs[:, :, :n]
// betas).
#pragma once

#include <string>
#include <vector>

namespace dsag::prep {

struct BodyModel {
  std::string source;    // The file read, for messages.
  int num_vertices = 0;  // V.
  int num_shapes = 0;    // S: shape directions (SMPL-X 2020 files: 300 shape + 100 expression).
  int num_joints = 0;    // K: 55 (SMPL-X), 52 (SMPL-H) or 24 (SMPL).
  std::vector<double> v_template;   // V*3.
  std::vector<double> shapedirs;    // V*3*S, C order.
  std::vector<double> j_regressor;  // K*V, C order.
  std::vector<int> parents;         // K; -1 for the root.
};

// Reads the four arrays (other members, e.g. posedirs or weights, are never
// inflated). Throws core::InputError naming the file and the key for a
// missing key, a wrong shape or dtype, a non-finite value, a K other than 55,
// 52 or 24, a kintree_table whose parents differ from PROTOCOL.md's for that
// K, or a J_regressor stored as a pickled scipy sparse matrix (an object
// array: convert it to a dense array first).
BodyModel LoadBodyModel(const std::string& npz_path);

// 52*3 smplh52 rest offsets (child minus parent, offset 0 = 0: the root is
// the pelvis position) of the subject with `betas` (num_betas values; only
// the first min(num_betas, S) shape directions exist, so betas beyond S must
// be 0, else InputError naming shapedirs). SMPL-X models give smplh52 by
// dropping the jaw and eyes. SMPL (24) has no fingers: they are
// core::RestOffsets' template fingers (wrist to finger bases included),
// scaled by the model's arm length (shoulder to wrist, mean of both sides)
// over the template's. Throws core::UsageError when betas is null with
// num_betas > 0 or num_betas < 0.
std::vector<double> RestOffsetsFromBetas(const BodyModel& model, const double* betas,
                                         int num_betas);

// The model's K rest joint positions (K*3, the model's own frame and
// order) of the subject with `betas`: J_regressor (v_template + shapedirs
// betas). Same checks as RestOffsetsFromBetas.
std::vector<double> RestJointsFromBetas(const BodyModel& model, const double* betas, int num_betas);

}  // namespace dsag::prep
