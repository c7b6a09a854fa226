// Fuzz target for the .npz (zip) reader: any input may be rejected with
// core::InputError; any other exception, a crash or a failed round trip is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "core/error.h"
#include "formats/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using dsag::formats::NpzArchive;
  // Listing reads only the central directory; it must agree with parsing.
  size_t listed = 0;
  try {
    listed = dsag::formats::ListNpzKeys(data, size, "fuzz.npz").size();
  } catch (const dsag::core::InputError&) {
    return 0;
  }
  NpzArchive archive;
  try {
    archive = dsag::formats::ParseNpz(data, size, "fuzz.npz");
  } catch (const dsag::core::InputError&) {
    return 0;
  }
  if (archive.size() > listed) std::abort();
  // What we read, we must write back and read again unchanged.
  for (bool compressed : {false, true}) {
    const std::vector<uint8_t> bytes = dsag::formats::SerializeNpz(archive, compressed);
    const NpzArchive again = dsag::formats::ParseNpz(bytes.data(), bytes.size(), "round trip");
    if (again.size() != archive.size()) std::abort();
    for (const auto& [key, array] : archive) {
      const auto it = again.find(key);
      if (it == again.end() || it->second.shape != array.shape || it->second.dtype != array.dtype ||
          it->second.data != array.data) {
        std::abort();
      }
    }
  }
  return 0;
}
