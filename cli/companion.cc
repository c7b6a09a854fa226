#include "cli/companion.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <vector>

namespace dsag::cli {

const char* CompanionName(Companion c) {
  switch (c) {
    case Companion::kCore:
      return "dsag-core";
    case Companion::kRender:
      return "dsag-render";
    case Companion::kTorch:
      return "dsag-torch";
  }
  return "dsag-core";
}

std::string CompanionPath(Companion c) {
  if (const char* dir = std::getenv("DSAG_LIBEXEC_DIR"); dir != nullptr && *dir != '\0')
    return (std::filesystem::path(dir) / CompanionName(c)).string();
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return CompanionName(c);  // execvp below then searches PATH
  return (self.parent_path() / CompanionName(c)).string();
}

int ExecCompanion(Companion c, int argc, char** argv) {
  const std::string path = CompanionPath(c);
  std::vector<char*> args;
  args.reserve(argc + 2);
  args.push_back(const_cast<char*>(path.c_str()));
  for (int i = 0; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  std::fflush(stdout);
  std::fflush(stderr);
  if (path.find('/') != std::string::npos)
    execv(path.c_str(), args.data());
  else
    execvp(path.c_str(), args.data());
  const int err = errno;
  std::fprintf(stderr,
               "internal error: 'dsag %s' runs in %s, which could not be started (%s: %s); "
               "it is built and installed beside dsag\n",
               argc > 0 ? argv[0] : "", CompanionName(c), path.c_str(), std::strerror(err));
  return 2;
}

}  // namespace dsag::cli
