#include "model/dsag_data.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include "core/error.h"

namespace dsag::model {

StreamLayout LayoutFor(const core::Skeleton& s, const DsagConfig& config) {
  StreamLayout l;
  const bool fingers = config.hand_stream && s.hand_joints.size() >= 8;
  std::vector<bool> in_hand(s.num_joints(), false);
  if (fingers)
    for (int j : s.hand_joints) in_hand[j] = true;
  for (int j = 0; j < s.num_joints(); ++j)
    if (!in_hand[j]) l.body.push_back(j);
  if (fingers) l.hand = s.hand_joints;
  for (size_t k = 0; k < l.body.size(); ++k) {
    const std::string& name = s.names[l.body[k]];
    for (const char* part : {"hip", "knee", "ankle", "foot"})
      if (name.find(part) != std::string::npos) {
        l.legs.push_back(static_cast<int>(k));
        break;
      }
  }
  return l;
}

std::vector<float> DurationCurve(int length, int frames) {
  std::vector<float> c(frames);
  for (int t = 0; t < frames; ++t)
    c[t] = std::min(1.0f, static_cast<float>(static_cast<double>(t) / length));
  c[frames - 1] = 1.0f;
  return c;
}

int LengthFromCurve(const float* curve, int frames, double threshold) {
  int n = 0;
  for (int t = 0; t < frames; ++t) n += curve[t] < threshold;
  return std::max(1, n);
}

SequenceSource SourceOf(std::vector<core::Sequence> sequences) {
  auto held = std::make_shared<const std::vector<core::Sequence>>(std::move(sequences));
  SequenceSource s;
  s.count = static_cast<int64_t>(held->size());
  s.read = [held](int64_t i) { return held->at(static_cast<size_t>(i)); };
  return s;
}

size_t DsagMotionBytes(const core::Skeleton& skeleton, const DsagConfig& c) {
  const StreamLayout l = LayoutFor(skeleton, c);
  const size_t T = c.frames, P = c.actors;
  return sizeof(float) * (T * P * (l.body.size() + l.hand.size()) * 6 + T * 3 * P + T * P * 6 + T);
}

namespace {

DsagData EmptyDsagData(int64_t n, const core::Skeleton& skeleton, const DsagConfig& c, bool with_motion) {
  DsagData d;
  d.n = n;
  d.frames = c.frames;
  d.actors = c.actors;
  d.joints = skeleton.num_joints();
  d.layout = LayoutFor(skeleton, c);
  const size_t T = c.frames, P = c.actors, J = d.joints;
  const size_t Jb = d.layout.body.size(), Jh = d.layout.hand.size(), m = static_cast<size_t>(n);
  if (with_motion) {
    d.body.resize(m * T * P * Jb * 6);
    d.hand.resize(m * T * P * Jh * 6);
    d.root.resize(m * T * 3 * P);
    d.wrist.resize(m * T * P * 6);
    d.duration.resize(m * T);
  }
  d.offsets.resize(m * P * J * 3);
  d.viewpoint.resize(m * 6);
  d.start_root.resize(m * 3);
  d.label.resize(m);
  d.length.resize(m);
  d.leg.resize(m);
  d.num_actors.resize(m);
  return d;
}

// Row i of `d` from `q` (its motion arrays only when d has them).
void FillDsagRow(const core::Sequence& q, size_t i, const core::Skeleton& skeleton,
                 const std::vector<int>& class_source_ids, const DsagConfig& c, const std::string& source,
                 DsagData* out) {
  DsagData& d = *out;
  const int T = c.frames, P = c.actors, J = d.joints;
  const int Jb = static_cast<int>(d.layout.body.size()), Jh = static_cast<int>(d.layout.hand.size());
  const int wrists[2] = {skeleton.right_wrist, skeleton.left_wrist};
  if (q.actors.empty() || q.num_frames < 1)
    throw core::InputError(source, q.name, "a sequence without frames or actors");
  for (const auto& a : q.actors)
    if (a.rotations_6d.size() != static_cast<size_t>(q.num_frames) * J * 6)
      throw core::InputError(source, q.name + "/rotations_6d",
                             "the generator trains on local rotations; this sequence has none "
                             "(a dataset written with rotations, e.g. by prep or synth, is needed)");
  const int L = std::min(T, (q.num_frames + c.stride - 1) / c.stride);
  d.length[i] = L;
  d.label[i] = q.label;
  d.num_actors[i] = static_cast<int>(q.actors.size());
  const int id = q.label >= 0 && q.label < static_cast<int>(class_source_ids.size()) ? class_source_ids[q.label] : -1;
  d.leg[i] = std::find(c.leg_classes.begin(), c.leg_classes.end(), id) != c.leg_classes.end();
  const auto actor = [&](int p) -> const core::ActorMotion& {
    return q.actors[std::min<size_t>(p, q.actors.size() - 1)];
  };
  for (int p = 0; p < P; ++p) {
    const auto& a = actor(p);
    std::copy(a.rest_offsets.begin(), a.rest_offsets.end(), d.offsets.begin() + (i * P + p) * J * 3);
  }
  const float* root0 = actor(0).root.data();
  std::copy(actor(0).rotations_6d.begin(), actor(0).rotations_6d.begin() + 6, d.viewpoint.begin() + i * 6);
  std::copy(root0, root0 + 3, d.start_root.begin() + i * 3);
  if (!d.has_motion()) return;
  for (int t = 0; t < T; ++t) {
    const int f = std::min(t, L - 1) * c.stride;
    for (int p = 0; p < P; ++p) {
      const auto& a = actor(p);
      const float* rot = a.rotations_6d.data() + static_cast<size_t>(f) * J * 6;
      float* b = d.body.data() + ((i * T + t) * P + p) * Jb * 6;
      for (int k = 0; k < Jb; ++k) std::memcpy(b + k * 6, rot + d.layout.body[k] * 6, 6 * sizeof(float));
      if (Jh > 0) {
        float* h = d.hand.data() + ((i * T + t) * P + p) * Jh * 6;
        for (int k = 0; k < Jh; ++k) std::memcpy(h + k * 6, rot + d.layout.hand[k] * 6, 6 * sizeof(float));
      }
      // Trajectory: actor 1 from its first step, the others relative to actor 1.
      float* r = d.root.data() + (i * T + t) * 3 * P + 3 * p;
      const float* ra = a.root.data() + 3 * f;
      for (int k = 0; k < 3; ++k) r[k] = p == 0 ? ra[k] - root0[k] : ra[k] - root0[3 * f + k];
      // Wrists relative to the actor's own root (FK without translation).
      float* w = d.wrist.data() + (i * T + t) * P * 6 + 6 * p;
      for (int s = 0; s < 2; ++s)
        for (int k = 0; k < 3; ++k)
          w[3 * s + k] = wrists[s] >= 0 ? a.joints[(static_cast<size_t>(f) * J + wrists[s]) * 3 + k] - ra[k] : 0.f;
    }
  }
  const std::vector<float> curve = DurationCurve(L, T);
  std::copy(curve.begin(), curve.end(), d.duration.begin() + i * T);
}

}  // namespace

DsagData MakeDsagData(const std::vector<core::Sequence>& sequences, const core::Skeleton& skeleton,
                      const std::vector<int>& class_source_ids, const DsagConfig& c,
                      const std::string& source) {
  DsagData d = EmptyDsagData(static_cast<int64_t>(sequences.size()), skeleton, c, /*with_motion=*/true);
  for (size_t i = 0; i < sequences.size(); ++i) FillDsagRow(sequences[i], i, skeleton, class_source_ids, c, source, &d);
  return d;
}

DsagData ScanDsagData(const SequenceSource& sequences, const core::Skeleton& skeleton,
                      const std::vector<int>& class_source_ids, const DsagConfig& c, const std::string& source,
                      bool with_motion) {
  DsagData d = EmptyDsagData(sequences.count, skeleton, c, with_motion);
  for (int64_t i = 0; i < sequences.count; ++i)
    FillDsagRow(sequences.read(i), static_cast<size_t>(i), skeleton, class_source_ids, c, source, &d);
  return d;
}

}  // namespace dsag::model
