// Fuzz target for NTU RGB+D's Kinect .skeleton parser and the body selection
// (prep/ntu_skeleton.h): any input may be rejected with core::InputError; any
// other exception, a crash or a result that breaks the promises is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "prep/ntu_skeleton.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace dsag::prep;
  KinectSkeletonFile file;
  try {
    file = ParseKinectSkeleton(std::string(reinterpret_cast<const char*>(data), size), "fuzz.skeleton");
  } catch (const dsag::core::InputError&) {
    return 0;
  }
  for (const KinectFrame& f : file.frames) {
    if (f.bodies.size() > static_cast<size_t>(kKinectMaxBodies)) std::abort();
    for (const KinectBody& b : f.bodies)
      for (float x : b.xyz)
        if (!std::isfinite(x)) std::abort();
  }
  for (int count : {1, 2}) {
    const BodySelection s = SelectBodies(file, count);
    if (s.bodies.size() > static_cast<size_t>(count)) std::abort();
    for (size_t i = 0; i < s.bodies.size(); ++i) {
      const SelectedBody& b = s.bodies[i];
      if (b.frames.empty() || b.xyz.size() != b.frames.size() * kKinectJoints * 3) std::abort();
      for (size_t k = 1; k < b.frames.size(); ++k)
        if (b.frames[k] <= b.frames[k - 1]) std::abort();
      if (i > 0 && s.bodies[i - 1].motion < b.motion) std::abort();
    }
  }
  return 0;
}
