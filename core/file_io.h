// Small file utilities every library may use.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace dsag::core {

// Writes bytes to `path` atomically: a temp file `<path>.tmp-<pid>-<n>` in the
// same folder, written, flushed and synced, then renamed over `path`. On any
// failure the temp file is removed and `path` is left as it was:
// EnvironmentError for a full disk, a quota, an I/O error or a read-only
// file system, InputError (naming `path`) for anything else.
void WriteFileAtomic(const std::string& path, const uint8_t* bytes, size_t size);
inline void WriteFileAtomic(const std::string& path, const std::string& text) {
  WriteFileAtomic(path, reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

}  // namespace dsag::core
