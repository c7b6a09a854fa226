#include "core/sequence.h"

#include <algorithm>
#include <cmath>

namespace dsag::core {

int Dataset::MaxActors() const {
  int p = 1;
  for (const auto& s : sequences) p = std::max<int>(p, static_cast<int>(s.actors.size()));
  return p;
}

int64_t Dataset::TotalFrames() const {
  int64_t f = 0;
  for (const auto& s : sequences) f += s.num_frames;
  return f;
}

namespace {

std::string CheckFloats(const std::vector<float>& v, size_t expected, const std::string& where) {
  if (v.size() != expected)
    return where + ": expected " + std::to_string(expected) + " values, found " +
           std::to_string(v.size());
  for (size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      return where + ": non-finite value at flat index " + std::to_string(i);
  return "";
}

}  // namespace

std::string CheckSequence(const Skeleton& skeleton, size_t num_classes, const Sequence& s,
                          bool metadata_only) {
  const size_t J = skeleton.num_joints();
  const std::string where = "sequence '" + s.name + "'";
  if (s.num_frames <= 0) return where + ": num_frames must be positive";
  if (s.actors.empty()) return where + ": has no actor";
  if (s.label < 0 || static_cast<size_t>(s.label) >= num_classes)
    return where + ": label " + std::to_string(s.label) + " outside [0, " +
           std::to_string(num_classes) + ")";
  if (!(s.fps > 0) || !std::isfinite(s.fps)) return where + ": fps must be positive";
  const size_t T = s.num_frames;
  for (size_t p = 0; p < s.actors.size(); ++p) {
    const auto& a = s.actors[p];
    const std::string aw = where + " actor " + std::to_string(p);
    std::string e;
    if (!(e = CheckFloats(a.rest_offsets, J * 3, aw + " rest_offsets")).empty()) return e;
    if (metadata_only) continue;
    if (!a.rotations_6d.empty() &&
        !(e = CheckFloats(a.rotations_6d, T * J * 6, aw + " rotations_6d")).empty())
      return e;
    if (!(e = CheckFloats(a.root, T * 3, aw + " root")).empty()) return e;
    if (!(e = CheckFloats(a.joints, T * J * 3, aw + " joints")).empty()) return e;
    if (a.valid.size() != T) return aw + " valid: expected " + std::to_string(T) + " values";
  }
  return "";
}

std::string CheckDataset(const Dataset& d, bool metadata_only) {
  if (d.skeleton.num_joints() == 0) return "skeleton has no joints";
  if (d.class_source_ids.size() != d.class_names.size())
    return "classes: names and source_ids differ in length";
  for (const auto& s : d.sequences)
    if (std::string e = CheckSequence(d.skeleton, d.class_names.size(), s, metadata_only);
        !e.empty())
      return e;
  return "";
}

}  // namespace dsag::core
