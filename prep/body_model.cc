#include "prep/body_model.h"

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/rest_template.h"
#include "core/skeleton.h"
#include "formats/npy.h"
#include "formats/zip.h"

namespace dsag::prep {
namespace {

using core::InputError;
using formats::DType;
using formats::NpyArray;

// Models larger than this are not body models (SMPL-X has 10475 vertices,
// 400 shape directions).
constexpr int64_t kMaxVertices = 1000000;
constexpr int64_t kMaxShapes = 10000;

// True when the member `key` holds an object array (its .npy header says
// descr '|O').
bool IsObjectMember(const std::vector<uint8_t>& bytes, const std::string& source,
                    const std::string& key) {
  try {
    const formats::ZipReader zip(bytes.data(), bytes.size(), source);
    const formats::ZipEntry* e = zip.Find(key + ".npy");
    if (e == nullptr) return false;
    std::vector<uint8_t> scratch;
    const formats::ByteView v = zip.Extract(*e, &scratch);
    const std::string head(reinterpret_cast<const char*>(v.data), std::min<size_t>(v.size, 4096));
    const size_t eol = head.find('\n');
    return head.substr(0, eol).find("'|O'") != std::string::npos;
  } catch (const InputError&) {
    return false;
  }
}

NpyArray Member(const std::vector<uint8_t>& bytes, const std::string& source,
                const std::string& key, size_t rank) {
  NpyArray a;
  try {
    a = formats::ParseNpzMember(bytes.data(), bytes.size(), source, key);
  } catch (const InputError&) {
    if (key == "J_regressor" && IsObjectMember(bytes, source, key)) {
      throw InputError(source, key,
                       "J_regressor is an object array (a pickled scipy sparse matrix), which "
                       "dsag never unpickles: convert it to a dense array first, e.g. "
                       "m = dict(np.load(f, allow_pickle=True)); m['J_regressor'] = "
                       "m['J_regressor'].item().toarray(); np.savez(out, **m)");
    }
    throw;
  }
  if (a.dtype == DType::kUnicode || a.dtype == DType::kBytes || a.shape.size() != rank) {
    throw InputError(source, key,
                     "expected a numeric array of rank " + std::to_string(rank) + ", found " +
                         (a.dtype == DType::kUnicode || a.dtype == DType::kBytes
                              ? std::string("a string array")
                              : "shape " + formats::ShapeRepr(a.shape)));
  }
  return a;
}

std::vector<double> Finite(const NpyArray& a, const std::string& source, const std::string& key) {
  std::vector<double> v = a.ToDouble();
  for (size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      throw InputError(source, key,
                       "expected finite values, found one at flat index " + std::to_string(i));
  return v;
}

// PROTOCOL.md §1's parents for each supported K.
std::vector<int> ExpectedParents(int k) {
  switch (k) {
    case 55:
      return core::MakeSkeleton(core::Topology::kSmplx55).parents;
    case 52:
      return core::MakeSkeleton(core::Topology::kSmplh52).parents;
    case 24:
      return core::MakeSkeleton(core::Topology::kSmpl24).parents;
    default:
      return {};
  }
}

}  // namespace

BodyModel LoadBodyModel(const std::string& npz_path) {
  const std::vector<uint8_t> bytes = formats::ReadFileBytes(npz_path);
  BodyModel m;
  m.source = npz_path;
  const NpyArray vt = Member(bytes, npz_path, "v_template", 2);
  if (vt.shape[1] != 3 || vt.shape[0] < 1 || vt.shape[0] > kMaxVertices) {
    throw InputError(npz_path, "v_template",
                     "expected shape (V, 3) with 1 <= V <= " + std::to_string(kMaxVertices) +
                         ", found " + formats::ShapeRepr(vt.shape));
  }
  const int64_t V = vt.shape[0];
  const NpyArray sd = Member(bytes, npz_path, "shapedirs", 3);
  if (sd.shape[0] != V || sd.shape[1] != 3 || sd.shape[2] < 1 || sd.shape[2] > kMaxShapes) {
    throw InputError(npz_path, "shapedirs",
                     "expected shape (" + std::to_string(V) + ", 3, S) with 1 <= S <= " +
                         std::to_string(kMaxShapes) + ", found " + formats::ShapeRepr(sd.shape));
  }
  const NpyArray kt = Member(bytes, npz_path, "kintree_table", 2);
  if (kt.shape[0] != 2 || ExpectedParents(static_cast<int>(kt.shape[1])).empty()) {
    throw InputError(npz_path, "kintree_table",
                     "expected shape (2, K) with K = 55 (SMPL-X), 52 (SMPL-H) or 24 (SMPL), "
                     "found " +
                         formats::ShapeRepr(kt.shape));
  }
  const int K = static_cast<int>(kt.shape[1]);
  const NpyArray jr = Member(bytes, npz_path, "J_regressor", 2);
  if (jr.shape[0] != K || jr.shape[1] != V) {
    throw InputError(npz_path, "J_regressor",
                     "expected shape (" + std::to_string(K) + ", " + std::to_string(V) +
                         ") (K joints of kintree_table, V vertices of v_template), found " +
                         formats::ShapeRepr(jr.shape));
  }

  // kintree_table: row 0 parents (the root's is -1 or 2^32 - 1, as SMPL-X
  // files store it), row 1 the joint ids 0..K-1.
  const std::vector<double> table = Finite(kt, npz_path, "kintree_table");
  const std::vector<int> expected = ExpectedParents(K);
  m.parents.assign(K, -1);
  for (int j = 0; j < K; ++j) {
    const double parent = table[j], id = table[K + j];
    if (id != j) {
      throw InputError(npz_path, "kintree_table",
                       "expected joint ids 0.." + std::to_string(K - 1) + " in row 1, found " +
                           std::to_string(static_cast<int64_t>(id)) + " at column " +
                           std::to_string(j));
    }
    if (j == 0) {
      if (parent != -1 && parent != 4294967295.0) {
        throw InputError(npz_path, "kintree_table",
                         "expected the root's parent -1 (or 4294967295), found " +
                             std::to_string(static_cast<int64_t>(parent)));
      }
      continue;
    }
    if (parent != expected[j]) {
      throw InputError(npz_path, "kintree_table",
                       "parent of joint " + std::to_string(j) + " is " +
                           std::to_string(static_cast<int64_t>(parent)) + ", expected " +
                           std::to_string(expected[j]) + " (the " + std::to_string(K) +
                           "-joint parents of PROTOCOL.md)");
    }
    m.parents[j] = expected[j];
  }
  m.num_vertices = static_cast<int>(V);
  m.num_shapes = static_cast<int>(sd.shape[2]);
  m.num_joints = K;
  m.v_template = Finite(vt, npz_path, "v_template");
  m.shapedirs = Finite(sd, npz_path, "shapedirs");
  m.j_regressor = Finite(jr, npz_path, "J_regressor");
  return m;
}

std::vector<double> RestJointsFromBetas(const BodyModel& model, const double* betas,
                                        int num_betas) {
  if (num_betas < 0 || (num_betas > 0 && betas == nullptr))
    throw core::UsageError("RestJointsFromBetas: need num_betas >= 0 values");
  const int V = model.num_vertices, S = model.num_shapes, K = model.num_joints;
  // A model not made by LoadBodyModel must still be consistent before indexing.
  if ((K != 55 && K != 52 && K != 24) || V < 1 || S < 1 ||
      model.v_template.size() != static_cast<size_t>(V) * 3 ||
      model.shapedirs.size() != static_cast<size_t>(V) * 3 * S ||
      model.j_regressor.size() != static_cast<size_t>(K) * V) {
    throw core::UsageError(
        "RestJointsFromBetas: inconsistent BodyModel sizes (use LoadBodyModel)");
  }
  const int n = std::min(num_betas, S);
  for (int i = n; i < num_betas; ++i) {
    if (betas[i] != 0.0) {
      throw InputError(model.source, "shapedirs",
                       "the model has " + std::to_string(S) + " shape directions, but beta " +
                           std::to_string(i) + " is " + std::to_string(betas[i]));
    }
  }
  // Shaped vertices, then the regressed rest joints.
  std::vector<double> v(model.v_template);
  for (int i = 0; i < V * 3; ++i) {
    const double* dirs = &model.shapedirs[static_cast<size_t>(i) * S];
    double s = 0;
    for (int k = 0; k < n; ++k) s += dirs[k] * betas[k];
    v[i] += s;
  }
  std::vector<double> joints(static_cast<size_t>(K) * 3, 0.0);
  for (int j = 0; j < K; ++j) {
    const double* w = &model.j_regressor[static_cast<size_t>(j) * V];
    for (int i = 0; i < V; ++i)
      for (int c = 0; c < 3; ++c) joints[3 * j + c] += w[i] * v[3 * i + c];
  }

  return joints;
}

std::vector<double> RestOffsetsFromBetas(const BodyModel& model, const double* betas,
                                         int num_betas) {
  const std::vector<double> joints = RestJointsFromBetas(model, betas, num_betas);
  const int K = model.num_joints;
  const core::Skeleton smplh = core::MakeSkeleton(core::Topology::kSmplh52);
  std::vector<double> pos(52 * 3, 0.0);  // smplh52 rest joint positions.
  const int body = K == 24 ? 22 : 52;
  for (int j = 0; j < body; ++j) {
    const int src = K == 55 ? core::Smplh52FromSmplx55()[j] : j;
    for (int c = 0; c < 3; ++c) pos[3 * j + c] = joints[3 * src + c];
  }
  std::vector<double> off(52 * 3, 0.0);
  for (int j = 1; j < body; ++j)
    for (int c = 0; c < 3; ++c) off[3 * j + c] = pos[3 * j + c] - pos[3 * smplh.parents[j] + c];
  if (K == 24) {
    // Template fingers, scaled by the arm length.
    const std::vector<double> tmpl = core::RestOffsets(smplh, core::kDefaultHeightM);
    auto len = [](const std::vector<double>& o, int j) {
      return Eigen::Vector3d(o[3 * j], o[3 * j + 1], o[3 * j + 2]).norm();
    };
    // Elbows 18, 19 (from shoulders) and wrists 20, 21 (from elbows).
    const double arm = len(off, 18) + len(off, 19) + len(off, 20) + len(off, 21);
    const double tmpl_arm = len(tmpl, 18) + len(tmpl, 19) + len(tmpl, 20) + len(tmpl, 21);
    const double scale = arm / tmpl_arm;
    for (int j = 22; j < 52; ++j)
      for (int c = 0; c < 3; ++c) off[3 * j + c] = scale * tmpl[3 * j + c];
  }
  return off;
}

}  // namespace dsag::prep
