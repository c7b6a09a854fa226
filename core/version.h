// Build provenance written into every output file.
#pragma once

#include <string>

#include "core/sequence.h"

namespace dsag::core {

std::string Version();  // e.g. "0.1.0".
std::string GitSha();   // Short revision the build was configured from, or "unknown".

// Current UTC time as ISO 8601 ("2026-12-12T05:00:00Z"). Honours
// SOURCE_DATE_EPOCH (reproducible-builds convention) so that runs that must
// give identical bytes can pin the time.
std::string UtcNow();

// Provenance for a file a command writes now.
Provenance MakeProvenance(const std::string& source, const std::string& command_line,
                          const std::string& config_yaml = "");

}  // namespace dsag::core
