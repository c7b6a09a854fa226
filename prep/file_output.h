// Plain file writes for outputs made of many small files (a synthetic
// corpus): no temp file, no fsync, so tens of thousands of files cost
// milliseconds, not minutes. Commands that need a file to appear complete or
// not at all use formats::WriteFileAtomic instead (the corpus writes its
// manifest that way, last).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dsag::prep {

// Writes `bytes` to `path`, replacing it. Throws core::InputError naming the
// path when it cannot be created or written.
void WritePlainFile(const std::string& path, const std::vector<uint8_t>& bytes);

// Creates `path` and its parents. Throws core::InputError when it cannot.
void MakeDirectories(const std::string& path);

}  // namespace dsag::prep
