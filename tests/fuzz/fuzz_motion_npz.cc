// Fuzz target for the .npz forms of a labelled set: a generated set (joints,
// labels [, lengths]; formats/motion_set.h) and a saved real side
// (metrics/saved_real.h). Any input may be rejected with core::InputError;
// any other exception or a crash is a bug, and what is accepted must be
// consistent (one label and one length per sequence, lengths within T).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "core/error.h"
#include "formats/motion_set.h"
#include "formats/npy.h"
#include "metrics/saved_real.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  dsag::formats::NpzArchive archive;
  try {
    archive = dsag::formats::ParseNpz(data, size, "fuzz.npz");
  } catch (const dsag::core::InputError&) {
    return 0;
  }
  try {
    const dsag::formats::MotionSet set = dsag::formats::MotionSet::FromNpz(archive, "fuzz.npz");
    std::vector<float> buffer;
    for (int64_t i = 0; i < set.size(); ++i) {
      if (set.frames(i) < 1 || set.frames(i) > set.max_frames() || set.label(i) < 0) std::abort();
      const dsag::core::JointsView v = set.Joints(i, &buffer);
      if (v.frames != set.frames(i) || v.joints != set.num_joints()) std::abort();
    }
    (void)set.ContentChecksum();
  } catch (const dsag::core::InputError&) {
  }
  try {
    const dsag::metrics::RealSide r = dsag::metrics::SavedRealFromNpz(archive, "fuzz.npz");
    const auto& s = r.side;
    if (static_cast<int64_t>(s.classes.size()) != s.n) std::abort();
    if (s.joints.size() != static_cast<size_t>(s.n * s.frames * s.dim)) std::abort();
    for (int c : s.classes)
      if (c < 0 || c >= static_cast<int>(r.class_names.size())) std::abort();
    if (r.has_features && (s.target.size() != static_cast<size_t>(s.n) ||
                           s.features.size() != static_cast<size_t>(s.n * s.feature_dim)))
      std::abort();
  } catch (const dsag::core::InputError&) {
  }
  return 0;
}
