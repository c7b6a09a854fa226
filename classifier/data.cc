#include "classifier/data.h"

#include <tbb/parallel_for.h>

#include <cstring>

#include "core/error.h"

namespace dsag::classifier {
namespace {

uint64_t Fnv(uint64_t h, const void* data, size_t n) {
  const auto* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  return h;
}

}  // namespace

MotionSet::MotionSet(const std::string& path, const formats::SplitSelector& split)
    : path_(path), reader_(path) {
  const auto& meta = reader_.metadata();
  if (split.name.empty()) {
    for (int64_t i = 0; i < static_cast<int64_t>(meta.size()); ++i) indices_.push_back(i);
  } else {
    indices_ = formats::SelectSplit(meta, split.name, split.part, path);
  }
  if (indices_.empty())
    throw core::InputError(path, split.name.empty() ? "/sequences" : "/sequences/split_" + split.name,
                           "the selection " + (split.name.empty() ? std::string("(all)") : split.ToString()) +
                               " holds no sequence");
  const int classes = static_cast<int>(reader_.class_names().size());
  for (int64_t i : indices_) {
    const int label = meta[i].label;
    if (label < 0 || label >= classes)
      throw core::InputError(path, "/sequences/label",
                             "sequence " + meta[i].name + " has label " + std::to_string(label) +
                                 " outside the " + std::to_string(classes) + " classes");
    labels_.push_back(label);
  }
}

const std::string& MotionSet::name(int64_t i) const { return reader_.metadata()[indices_[i]].name; }

JointsView MotionSet::Joints(int64_t i, std::vector<float>* buffer) const {
  const core::Sequence s = reader_.ReadSequence(indices_[i]);
  const int J = reader_.skeleton().num_joints();
  const int P = static_cast<int>(s.actors.size());
  buffer->assign(static_cast<size_t>(s.num_frames) * P * J * 3, 0.0f);
  for (int p = 0; p < P; ++p) {
    const std::vector<float>& joints = s.actors[p].joints;
    if (joints.size() != static_cast<size_t>(s.num_frames) * J * 3)
      throw core::InputError(path_, "/frames/joints",
                             "sequence " + s.name + " has no joints for actor " + std::to_string(p + 1));
    for (int t = 0; t < s.num_frames; ++t)
      std::memcpy(buffer->data() + ((static_cast<size_t>(t) * P + p) * J) * 3,
                  joints.data() + static_cast<size_t>(t) * J * 3, sizeof(float) * J * 3);
  }
  for (float v : *buffer)
    if (!std::isfinite(v))
      throw core::InputError(path_, "/frames/joints", "sequence " + s.name + " holds NaN or infinity");
  return {buffer->data(), s.num_frames, P, J};
}

std::string MotionSet::ContentChecksum() const {
  uint64_t h = 0xcbf29ce484222325ull;
  const std::string topo = skeleton().Id();
  h = Fnv(h, topo.data(), topo.size());
  for (size_t c = 0; c < class_names().size(); ++c) {
    h = Fnv(h, class_names()[c].data(), class_names()[c].size());
    h = Fnv(h, &class_source_ids()[c], sizeof(int));
  }
  const auto& meta = reader_.metadata();
  for (size_t k = 0; k < indices_.size(); ++k) {
    const auto& s = meta[indices_[k]];
    h = Fnv(h, s.name.data(), s.name.size());
    h = Fnv(h, &labels_[k], sizeof(int));
    h = Fnv(h, &s.num_frames, sizeof(int));
  }
  char buf[32];  // "fnv1a64:" + 16 hex digits + NUL
  std::snprintf(buf, sizeof(buf), "fnv1a64:%016llx", static_cast<unsigned long long>(h));
  return buf;
}

Batch MakeBatch(const MotionSet& set, const std::vector<int64_t>& items,
                const std::vector<int>& class_of_label, const InputTransform& transform,
                bool train, uint64_t seed, int64_t epoch) {
  const int64_t B = static_cast<int64_t>(items.size());
  const int V = set.skeleton().num_joints();
  const int64_t per = static_cast<int64_t>(3) * transform.window * V * transform.num_person;
  Batch b;
  b.x = torch::empty({B, 3, transform.window, V, transform.num_person}, torch::kFloat32);
  b.y = torch::empty({B}, torch::kInt64);
  float* x = b.x.data_ptr<float>();
  int64_t* y = b.y.data_ptr<int64_t>();
  tbb::parallel_for(int64_t{0}, B, [&](int64_t k) {
    std::vector<float> buffer;
    const JointsView view = set.Joints(items[k], &buffer);
    BuildSample(view, transform, train, SampleKey(seed, epoch, items[k]), x + k * per);
    y[k] = class_of_label.at(set.label(items[k]));
  });
  return b;
}

}  // namespace dsag::classifier
