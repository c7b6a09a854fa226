// Fuzz target for the ExPose params reader (prep/expose_reader.h): any input
// may be rejected with core::InputError; any other exception, a crash or a
// detection that breaks the reader's promises is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "core/error.h"
#include "prep/expose_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const dsag::prep::ExposeReadOptions options;
  dsag::prep::Detection d;
  try {
    d = dsag::prep::ParseExposeParams(data, size, "fuzz_params.npz", options);
  } catch (const dsag::core::InputError&) {
    return 0;
  }
  // What is accepted is complete and finite, with the root in front of the camera.
  if (d.rotations.size() != 52 * 9 || d.joints.size() != 52 * 3) std::abort();
  for (double x : d.rotations)
    if (!std::isfinite(x)) std::abort();
  for (double x : d.joints)
    if (!std::isfinite(x)) std::abort();
  if (!(d.root[2] > 0)) std::abort();
  return 0;
}
