// PyTorch state_dict files (formats/torch_state_dict.h): anything but an
// InputError is a bug.
#include <cstddef>
#include <cstdint>

#include "core/error.h"
#include "formats/torch_state_dict.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    dsag::formats::TorchReadOptions options;
    options.max_bytes = 64 << 20;
    dsag::formats::ParseTorchStateDict(data, size, "fuzz", options);
  } catch (const dsag::core::InputError&) {
  }
  return 0;
}
