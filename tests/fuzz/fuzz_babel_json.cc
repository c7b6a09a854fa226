// Fuzz target for BABEL's annotation JSON (prep/babel.h): any input may be
// rejected with core::InputError; any other exception, a crash or an entry
// that breaks the reader's promises is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "prep/babel.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<dsag::prep::BabelEntry> entries;
  try {
    entries = dsag::prep::ParseBabelJson(std::string(reinterpret_cast<const char*>(data), size),
                                         "fuzz.json", 1);
  } catch (const dsag::core::InputError&) {
    return 0;
  }
  for (const auto& e : entries) {
    if (e.split != 1 || !std::isfinite(e.dur) || e.dur < 0) std::abort();
    for (const auto& s : e.segments)
      if (!(s.start_t >= 0 && s.end_t >= s.start_t && std::isfinite(s.end_t))) std::abort();
  }
  return 0;
}
