#include "formats/motion_set.h"

#include <algorithm>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "core/checksum.h"
#include "core/error.h"
#include "formats/dataset.h"
#include "formats/npy.h"

namespace dsag::formats {
namespace {

using core::Fnv1a64;
using core::FnvText;

std::vector<int64_t> IntegerVector(const NpyArray& a, const std::string& source,
                                   const std::string& field, int64_t n) {
  if (a.dtype != DType::kInt32 && a.dtype != DType::kInt64 && a.dtype != DType::kUInt8)
    throw core::InputError(source, field, "expected integers (int32, int64 or uint8)");
  if (a.shape.size() != 1 || a.shape[0] != n)
    throw core::InputError(source, field,
                           "expected shape (" + std::to_string(n) + ",), one per sequence, found " +
                               ShapeRepr(a.shape));
  return a.ToInt64();
}

}  // namespace

MotionFileKind DetectMotionFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw core::InputError(path, "", "cannot be opened for reading");
  char head[8] = {};
  in.read(head, sizeof(head));
  if (in.gcount() >= 8 && std::memcmp(head, "\x89HDF\r\n\x1a\n", 8) == 0)
    return MotionFileKind::kDataset;
  if (in.gcount() >= 6 && std::memcmp(head, "\x93NUMPY", 6) == 0) return MotionFileKind::kNpy;
  if (in.gcount() >= 4 && head[0] == 'P' && head[1] == 'K') return MotionFileKind::kNpz;
  throw core::InputError(path, "",
                         "is neither a dataset (.h5), a NumPy array (.npy) nor an .npz archive");
}

std::string TopologyForJointCount(int joints) {
  switch (joints) {
    case 52:
      return "smplh52";
    case 55:
      return "smplx55";
    case 24:
      return "smpl24";
    case 25:
      return "ntu25";
    case 32:
      return "h36m32";
    default:
      return "";
  }
}

struct MotionSet::Impl {
  std::string path;
  std::string describe;
  std::string source_kind;
  // Dataset backend.
  std::unique_ptr<DatasetReader> reader;
  std::vector<int64_t> indices;
  // NumPy backend.
  std::vector<float> values;  // N × T × P × J × 3
  std::vector<std::string> names;
  int64_t stride = 0;         // floats per sequence
  std::vector<int> lengths;
  // Actors of each sequence: trailing slots that are zero in every frame of
  // the sequence are absent (a one-actor sequence in a two-actor array).
  std::vector<int> present;
  int max_frames = 0, actors = 0, joints = 0;
  bool has_skeleton = false;
  core::Skeleton skeleton;
  std::vector<std::string> class_names;
  std::vector<int> class_source_ids;
  std::vector<int> labels;
  bool has_labels = true;
  // Generated datasets of several replications: each row's, 1-based.
  std::vector<int> replication;
  int replications = 1;
  core::Canonical canonical;
};

MotionSet::MotionSet() : impl_(std::make_unique<Impl>()) {}
MotionSet::~MotionSet() = default;
MotionSet::MotionSet(MotionSet&&) noexcept = default;
MotionSet& MotionSet::operator=(MotionSet&&) noexcept = default;

MotionSet::MotionSet(const std::string& path, const SplitSelector& split) : MotionSet() {
  Impl& m = *impl_;
  m.path = path;
  m.describe = split.name.empty() ? path : path + " (" + split.ToString() + ")";
  m.reader = std::make_unique<DatasetReader>(path);
  const auto& meta = m.reader->metadata();
  if (split.name.empty()) {
    for (int64_t i = 0; i < static_cast<int64_t>(meta.size()); ++i) m.indices.push_back(i);
  } else {
    m.indices = SelectSplit(meta, split.name, split.part, path);
  }
  if (m.indices.empty())
    throw core::InputError(
        path, split.name.empty() ? "/sequences" : "/sequences/split_" + split.name,
        "the selection " + (split.name.empty() ? std::string("(all)") : split.ToString()) +
            " holds no sequence");
  m.source_kind = m.reader->provenance().source;
  m.skeleton = m.reader->skeleton();
  m.has_skeleton = true;
  m.class_names = m.reader->class_names();
  m.class_source_ids = m.reader->class_source_ids();
  m.joints = m.skeleton.num_joints();
  m.actors = m.reader->max_actors();
  const int classes = static_cast<int>(m.class_names.size());
  for (int64_t i : m.indices) {
    const int label = meta[i].label;
    if (label < 0 || label >= classes)
      throw core::InputError(path, "/sequences/label",
                             "sequence " + meta[i].name + " has label " + std::to_string(label) +
                                 " outside the " + std::to_string(classes) + " classes");
    m.labels.push_back(label);
    m.max_frames = std::max(m.max_frames, meta[i].num_frames);
  }
  // `dsag generate --replications R` numbers its rows' replications 1..R;
  // real data's replication column (NTU's 1-2) is never read as one.
  if (m.source_kind == "generated") {
    int top = 0;
    bool numbered = true;
    for (int64_t i : m.indices) {
      numbered = numbered && meta[i].replication >= 1;
      top = std::max(top, meta[i].replication);
    }
    if (numbered && top > 1) {
      std::vector<bool> seen(top + 1, false);
      for (int64_t i : m.indices) {
        m.replication.push_back(meta[i].replication);
        seen[meta[i].replication] = true;
      }
      for (int r = 1; r <= top; ++r)
        if (!seen[r])
          throw core::InputError(path, "/sequences/replication",
                                 "the generated set numbers replications up to " + std::to_string(top) +
                                     " but holds none of replication " + std::to_string(r) +
                                     (split.name.empty() ? "" : " in " + split.ToString()));
      m.replications = top;
    }
  }
}

MotionSet MotionSet::Open(const MotionSpec& spec) {
  const MotionFileKind kind = DetectMotionFile(spec.path);
  if (kind == MotionFileKind::kDataset) {
    if (!spec.labels.empty() || !spec.lengths.empty())
      throw core::InputError(spec.path, "",
                             spec.role + " is a dataset, which carries its labels and lengths: "
                                         "give no label or length arrays with it");
    return MotionSet(spec.path, spec.split);
  }
  if (!spec.split.name.empty())
    throw core::InputError(spec.path, "",
                           spec.role + " is a NumPy file, which has no splits (a split selects "
                                       "sequences of a dataset .h5)");
  if (kind == MotionFileKind::kNpz) {
    if (!spec.labels.empty() || !spec.lengths.empty())
      throw core::InputError(spec.path, "",
                             spec.role + " is an .npz: its labels and lengths belong inside it");
    return FromNpz(ReadNpz(spec.path), spec.path, spec);
  }
  if (!spec.key.empty())
    throw core::InputError(spec.path, "",
                           spec.role + " is a .npy file: --key names a member of an .npz");
  if (spec.labels.empty() && !spec.labels_optional)
    throw core::InputError(spec.path, "labels",
                           spec.role + " is a joints .npy: give its labels (N,) .npy too");
  const NpyArray lengths = spec.lengths.empty() ? NpyArray() : ReadNpy(spec.lengths);
  const NpyArray labels = spec.labels.empty() ? NpyArray() : ReadNpy(spec.labels);
  return FromArrays(ReadNpy(spec.path), spec.labels.empty() ? nullptr : &labels,
                    spec.lengths.empty() ? nullptr : &lengths, spec.path, spec.path, spec.labels,
                    spec.lengths);
}

MotionSet MotionSet::FromNpz(const NpzArchive& archive, const std::string& path,
                             const MotionSpec& spec) {
  std::string key = spec.key;
  if (key.empty()) key = archive.size() == 1 ? archive.begin()->first : "joints";
  std::string members;
  for (const auto& [name, array] : archive) members += (members.empty() ? "" : ", ") + name;
  if (!archive.count(key))
    throw core::InputError(path, key,
                           "missing: an .npz motion set holds joints (N, T, ...) and labels (N,) "
                           "[and lengths (N,)]; --key names another joints member (members: " +
                               members + ")");
  const bool have_labels = key != "labels" && archive.count("labels");
  if (!have_labels && !spec.labels_optional)
    throw core::InputError(path, "labels",
                           "missing: an .npz motion set holds joints (N, T, ...) and labels (N,) "
                           "[and lengths (N,)] (members: " + members + ")");
  const NpyArray* lengths = archive.count("lengths") ? &archive.at("lengths") : nullptr;
  return FromArrays(archive.at(key), have_labels ? &archive.at("labels") : nullptr, lengths, path,
                    path + ":" + key, path + ":labels", path + ":lengths");
}

MotionSet MotionSet::FromArrays(const NpyArray& joints, const NpyArray* labels,
                                const NpyArray* lengths, const std::string& path,
                                const std::string& joints_src, const std::string& labels_src,
                                const std::string& lengths_src) {
  const bool have_lengths = lengths != nullptr;
  MotionSet set;
  Impl& m = *set.impl_;
  m.path = path;
  m.describe = path;
  m.source_kind = "numpy";
  if (joints.dtype != DType::kFloat32 && joints.dtype != DType::kFloat64)
    throw core::InputError(joints_src, "joints", "expected float32 or float64 values");
  const auto& s = joints.shape;
  const bool layout_ok = (s.size() == 3 && s[2] % 3 == 0) ||
                         ((s.size() == 4 || s.size() == 5) && s.back() == 3);
  if (!layout_ok)
    throw core::InputError(joints_src, "joints",
                           "expected shape (N, T, J*3), (N, T, J, 3) or (N, T, P, J, 3), found " +
                               ShapeRepr(s));
  for (int64_t e : s)
    if (e < 1) throw core::InputError(joints_src, "joints", "has an empty axis: " + ShapeRepr(s));
  if (s[1] > (1 << 20) || (s.size() == 5 && s[2] > 16))
    throw core::InputError(joints_src, "joints",
                           "implausible shape " + ShapeRepr(s) + " (T above 2^20 or P above 16)");
  const int64_t n = s[0];
  m.max_frames = static_cast<int>(s[1]);
  m.actors = s.size() == 5 ? static_cast<int>(s[2]) : 1;
  m.joints = static_cast<int>(s.size() == 3 ? s[2] / 3 : s[s.size() - 2]);
  m.stride = static_cast<int64_t>(m.max_frames) * m.actors * m.joints * 3;
  m.values = joints.ToFloat();
  for (size_t k = 0; k < m.values.size(); ++k)
    if (!std::isfinite(m.values[k]))
      throw core::InputError(joints_src, "joints",
                             "non-finite value in sequence " + std::to_string(k / m.stride) +
                                 " (flat index " + std::to_string(k) + ")");
  m.has_labels = labels != nullptr;
  if (labels == nullptr) m.labels.assign(n, 0);
  if (labels != nullptr)
    for (int64_t v : IntegerVector(*labels, labels_src, "labels", n)) {
      if (v < 0 || v > (1 << 20))
        throw core::InputError(labels_src, "labels",
                               "label " + std::to_string(v) + " is outside [0, 2^20]");
      m.labels.push_back(static_cast<int>(v));
    }
  m.lengths.assign(n, m.max_frames);
  if (have_lengths) {
    const std::vector<int64_t> l = IntegerVector(*lengths, lengths_src, "lengths", n);
    for (int64_t i = 0; i < n; ++i) {
      if (l[i] < 1 || l[i] > m.max_frames)
        throw core::InputError(lengths_src, "lengths",
                               "sequence " + std::to_string(i) + " has length " +
                                   std::to_string(l[i]) + ", expected 1.." +
                                   std::to_string(m.max_frames) + " (T of the joints)");
      m.lengths[i] = static_cast<int>(l[i]);
    }
  }
  const size_t per_actor = static_cast<size_t>(m.joints) * 3;
  m.present.assign(n, m.actors);
  for (int64_t i = 0; i < n; ++i) {
    const float* base = m.values.data() + i * m.stride;
    const auto slot_is_zero = [&](int a) {
      for (int t = 0; t < m.lengths[i]; ++t) {
        const float* p = base + (static_cast<size_t>(t) * m.actors + a) * per_actor;
        if (std::any_of(p, p + per_actor, [](float x) { return x != 0.0f; })) return false;
      }
      return true;
    };
    while (m.present[i] > 1 && slot_is_zero(m.present[i] - 1)) --m.present[i];
  }
  m.names.resize(n);
  for (int64_t i = 0; i < n; ++i) m.names[i] = "#" + std::to_string(i);
  const std::string topology = TopologyForJointCount(m.joints);
  if (!topology.empty()) {
    m.skeleton = core::SkeletonFromId(topology);
    m.has_skeleton = true;
  }
  return set;
}

bool MotionSet::is_dataset() const { return impl_->reader != nullptr; }
const std::string& MotionSet::path() const { return impl_->path; }
std::string MotionSet::Describe() const { return impl_->describe; }
const std::string& MotionSet::source_kind() const { return impl_->source_kind; }
int64_t MotionSet::size() const { return static_cast<int64_t>(impl_->labels.size()); }
bool MotionSet::has_labels() const { return impl_->has_labels; }
int MotionSet::label(int64_t i) const { return impl_->labels[i]; }
const std::vector<int>& MotionSet::labels() const { return impl_->labels; }
int MotionSet::max_frames() const { return impl_->max_frames; }
int MotionSet::actors() const { return impl_->actors; }
int MotionSet::num_joints() const { return impl_->joints; }
bool MotionSet::has_skeleton() const { return impl_->has_skeleton; }
const std::vector<std::string>& MotionSet::class_names() const { return impl_->class_names; }
const std::vector<int>& MotionSet::class_source_ids() const { return impl_->class_source_ids; }
bool MotionSet::has_class_table() const { return !impl_->class_names.empty(); }

int MotionSet::generated_replication(int64_t i) const {
  return impl_->replication.empty() ? 0 : impl_->replication[i];
}
int MotionSet::generated_replications() const { return impl_->replications; }

const std::string& MotionSet::name(int64_t i) const {
  if (impl_->reader) return impl_->reader->metadata()[impl_->indices[i]].name;
  return impl_->names[i];
}

int MotionSet::frames(int64_t i) const {
  if (impl_->reader) return impl_->reader->metadata()[impl_->indices[i]].num_frames;
  return impl_->lengths[i];
}

const core::Skeleton& MotionSet::skeleton() const {
  if (!impl_->has_skeleton)
    throw core::InputError(impl_->path, "joints",
                           std::to_string(impl_->joints) +
                               " joints per actor match no known topology (smplh52, smplx55, "
                               "smpl24, ntu25)");
  return impl_->skeleton;
}

void MotionSet::SetSkeleton(const core::Skeleton& skeleton) {
  if (impl_->reader) throw core::UsageError("a dataset's skeleton is its own");
  if (skeleton.num_joints() != impl_->joints)
    throw core::InputError(impl_->path, "joints",
                           "topology " + skeleton.Id() + " has " +
                               std::to_string(skeleton.num_joints()) + " joints, the arrays " +
                               std::to_string(impl_->joints));
  impl_->skeleton = skeleton;
  impl_->has_skeleton = true;
}

void MotionSet::AdoptClassTable(const std::vector<std::string>& names,
                                const std::vector<int>& source_ids, const std::string& from) {
  if (impl_->reader) throw core::UsageError("a dataset's class table is its own");
  if (source_ids.size() != names.size())
    throw core::UsageError("AdoptClassTable: names and source ids differ in length");
  for (int64_t i = 0; i < size(); ++i)
    if (impl_->labels[i] >= static_cast<int>(names.size()))
      throw core::InputError(impl_->path, "labels",
                             "label " + std::to_string(impl_->labels[i]) + " of sequence " +
                                 std::to_string(i) + " is not a class of " + from + " (" +
                                 std::to_string(names.size()) + " classes, 0.." +
                                 std::to_string(names.size() - 1) + ")");
  impl_->class_names = names;
  impl_->class_source_ids = source_ids;
}

int MotionSet::num_label_values() const {
  int out = 0;
  for (int l : impl_->labels) out = std::max(out, l + 1);
  return impl_->reader ? static_cast<int>(impl_->class_names.size()) : out;
}

core::JointsView MotionSet::Joints(int64_t i, std::vector<float>* buffer) const {
  const Impl& m = *impl_;
  if (!m.reader) {
    const float* base = m.values.data() + i * m.stride;
    const int frames = m.lengths[i];
    const size_t per_actor = static_cast<size_t>(m.joints) * 3;
    // Absent actors left out, as a dataset's one-actor sequence has one
    // actor: the classifier then leaves its slot empty and the MMD fills it
    // with actor 1, as for the real side.
    const int present = m.present[i];
    if (present == m.actors && m.canonical.IsIdentity()) return {base, frames, m.actors, m.joints};
    buffer->resize(static_cast<size_t>(frames) * present * per_actor);
    for (int t = 0; t < frames; ++t)
      std::copy_n(base + static_cast<size_t>(t) * m.actors * per_actor, present * per_actor,
                  buffer->data() + static_cast<size_t>(t) * present * per_actor);
    if (!m.canonical.IsIdentity()) m.canonical.Apply(buffer->data(), buffer->size() / 3);
    return {buffer->data(), frames, present, m.joints};
  }
  const core::Sequence s = m.reader->ReadSequence(m.indices[i]);
  const int J = m.joints;
  const int P = static_cast<int>(s.actors.size());
  buffer->assign(static_cast<size_t>(s.num_frames) * P * J * 3, 0.0f);
  for (int p = 0; p < P; ++p) {
    const std::vector<float>& joints = s.actors[p].joints;
    if (joints.size() != static_cast<size_t>(s.num_frames) * J * 3)
      throw core::InputError(m.path, "/frames/joints",
                             "sequence " + s.name + " has no joints for actor " +
                                 std::to_string(p + 1));
    for (int t = 0; t < s.num_frames; ++t)
      std::memcpy(buffer->data() + ((static_cast<size_t>(t) * P + p) * J) * 3,
                  joints.data() + static_cast<size_t>(t) * J * 3, sizeof(float) * J * 3);
  }
  for (float v : *buffer)
    if (!std::isfinite(v))
      throw core::InputError(m.path, "/frames/joints",
                             "sequence " + s.name + " holds NaN or infinity");
  m.canonical.Apply(buffer->data(), buffer->size() / 3);
  return {buffer->data(), s.num_frames, P, J};
}

void MotionSet::SetCanonical(const core::Canonical& canonical) { impl_->canonical = canonical; }
const core::Canonical& MotionSet::canonical() const { return impl_->canonical; }

std::string MotionSet::ContentChecksum() const {
  const Impl& m = *impl_;
  uint64_t h = core::kFnvOffset;
  if (!m.reader) {
    h = Fnv1a64(h, "numpy", 5);
    const int64_t shape[4] = {static_cast<int64_t>(m.labels.size()), m.max_frames, m.actors,
                              m.joints};  // the layout, not how the file spelled it
    h = Fnv1a64(h, shape, sizeof(shape));
    h = Fnv1a64(h, m.labels.data(), m.labels.size() * sizeof(int));
    h = Fnv1a64(h, m.lengths.data(), m.lengths.size() * sizeof(int));
    h = Fnv1a64(h, m.values.data(), m.values.size() * sizeof(float));
    return FnvText(h);
  }
  const std::string topo = m.skeleton.Id();
  h = Fnv1a64(h, topo.data(), topo.size());
  for (size_t c = 0; c < m.class_names.size(); ++c) {
    h = Fnv1a64(h, m.class_names[c].data(), m.class_names[c].size());
    h = Fnv1a64(h, &m.class_source_ids[c], sizeof(int));
  }
  const auto& meta = m.reader->metadata();
  for (size_t k = 0; k < m.indices.size(); ++k) {
    const auto& s = meta[m.indices[k]];
    h = Fnv1a64(h, s.name.data(), s.name.size());
    h = Fnv1a64(h, &m.labels[k], sizeof(int));
    h = Fnv1a64(h, &s.num_frames, sizeof(int));
  }
  return FnvText(h);
}

}  // namespace dsag::formats
