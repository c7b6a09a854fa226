// Files for tests: committed fixtures and scratch folders.
#pragma once

#include <netinet/in.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <unistd.h>
#include <sys/wait.h>

#include <cstdio>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

namespace dsag::testing {

// Path of tests/fixtures/<relative>. ctest sets DSAG_SOURCE_DIR; run by hand,
// the path is taken relative to this header.
inline std::string FixturePath(const std::string& relative) {
  namespace fs = std::filesystem;
  if (const char* root = std::getenv("DSAG_SOURCE_DIR"))
    return (fs::path(root) / "tests" / "fixtures" / relative).string();
  return (fs::path(__FILE__).parent_path().parent_path() / "fixtures" / relative).string();
}

// Path of the source tree's `relative` (tests/..., docs/...), the same way.
inline std::string SourcePath(const std::string& relative) {
  namespace fs = std::filesystem;
  if (const char* root = std::getenv("DSAG_SOURCE_DIR"))
    return (fs::path(root) / relative).string();
  return (fs::path(__FILE__).parent_path().parent_path().parent_path() / relative).string();
}

// The whole content of a file ("" when it cannot be read).
inline std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Runs `command` with /bin/sh, stdout and stderr into *output; its exit code
// (-1 when it did not exit normally).
int RunShell(const std::string& command, std::string* output);

// A fresh empty folder under the system temp dir (unique per process and
// object), removed with everything in it by the destructor.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "dsag-test-XXXXXX").string();
    if (!mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

inline int RunShell(const std::string& command, std::string* output) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return -1;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof(buf), pipe)) output->append(buf, n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A loopback TCP port nobody listens on now (the kernel's pick for port 0);
// -1 when the kernel gives none.
inline int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof(a);
  int port = -1;
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0)
    port = ntohs(a.sin_port);
  close(fd);
  return port;
}

}  // namespace dsag::testing
