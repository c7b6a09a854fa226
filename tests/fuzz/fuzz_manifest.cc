// Fuzz target for the --manifest CSV reader (prep/ntu.h): any input may be
// rejected with core::InputError; any other exception, a crash or an entry
// that breaks the reader's promises is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <set>
#include <string>

#include "core/error.h"
#include "prep/ntu.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<dsag::prep::ManifestEntry> rows;
  try {
    rows = dsag::prep::ParseManifest(text, "fuzz.csv");
  } catch (const dsag::core::InputError&) {
    return 0;
  }
  // Accepted rows have a name and a class, and folders and names are unique.
  std::set<std::string> folders, names;
  for (const auto& r : rows) {
    if (r.name.empty() || r.folder.empty()) std::abort();
    if (r.source_id < 0 && r.class_name.empty()) std::abort();
    if (!folders.insert(r.folder).second || !names.insert(r.name).second) std::abort();
    for (const auto& [split, value] : r.splits)
      if (split.empty() || value > 1) std::abort();
  }
  return 0;
}
