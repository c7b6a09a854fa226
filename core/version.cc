#include "core/version.h"

#include "core/text.h"
#include "dsag_git_sha.h"  // generated at build time (cmake/GitSha.cmake)

#include <cstdlib>
#include <ctime>

namespace dsag::core {

std::string Version() { return DSAG_VERSION; }
std::string GitSha() { return DSAG_GIT_SHA; }

std::string UtcNow() {
  std::time_t now = std::time(nullptr);
  if (const char* epoch = std::getenv("SOURCE_DATE_EPOCH")) {
    char* end = nullptr;
    const long long v = std::strtoll(epoch, &end, 10);
    if (end != epoch && *end == '\0' && v >= 0) now = static_cast<std::time_t>(v);
  }
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

Provenance MakeProvenance(const std::string& source, const std::string& command_line,
                          const std::string& config_yaml) {
  Provenance p;
  p.dsag_version = Version();
  p.git_sha = GitSha();
  // Arguments and paths are any bytes; the file's attributes are UTF-8.
  p.source = EscapeInvalidUtf8(source);
  p.command_line = EscapeInvalidUtf8(command_line);
  p.config_yaml = EscapeInvalidUtf8(config_yaml);
  p.created_utc = UtcNow();
  return p;
}

}  // namespace dsag::core
