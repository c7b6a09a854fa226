// Fuzz target for the .npy parser: any input may be rejected with
// core::InputError; any other exception, a crash or a failed round trip is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "core/error.h"
#include "formats/npy.h"

namespace {

using dsag::formats::DType;
using dsag::formats::NpyArray;

// Conversions must either succeed or throw InputError, never misbehave.
void Exercise(const NpyArray& array) {
  try {
    if (array.dtype == DType::kUnicode || array.dtype == DType::kBytes) {
      if (array.ToStrings().size() != static_cast<size_t>(array.size())) std::abort();
    } else {
      if (array.ToDouble().size() != static_cast<size_t>(array.size())) std::abort();
      array.ToFloat();
      array.ToInt64();
    }
  } catch (const dsag::core::InputError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  NpyArray array;
  try {
    array = dsag::formats::ParseNpy(data, size, "fuzz.npy");
  } catch (const dsag::core::InputError&) {
    return 0;
  }
  Exercise(array);
  // What we read, we must write back and read again unchanged.
  const std::vector<uint8_t> bytes = dsag::formats::SerializeNpy(array);
  const NpyArray again = dsag::formats::ParseNpy(bytes.data(), bytes.size(), "round trip");
  if (again.dtype != array.dtype || again.itemsize != array.itemsize ||
      again.shape != array.shape || again.fortran_order != array.fortran_order ||
      again.data != array.data) {
    std::abort();
  }
  return 0;
}
