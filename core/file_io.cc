#include "core/file_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "core/error.h"

namespace dsag::core {

void WriteFileAtomic(const std::string& path, const uint8_t* bytes, size_t size) {
  namespace fs = std::filesystem;
  static std::atomic<uint64_t> counter{0};
  const std::string tmp =
      path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1));
  auto fail = [&](const std::string& what, int err) {
    std::remove(tmp.c_str());
    ThrowSystemError(path, err, what);
  };
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) fail("cannot create " + tmp, errno);
  if (size > 0 && std::fwrite(bytes, 1, size, f) != size) {
    const int err = errno;
    std::fclose(f);
    fail("write failed", err);
  }
  // The data must be on disk before the rename makes it visible.
  if (std::fflush(f) != 0 || ::fsync(::fileno(f)) != 0) {
    const int err = errno;
    std::fclose(f);
    fail("flush failed", err);
  }
  if (std::fclose(f) != 0) fail("close failed", errno);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail("rename failed", errno);
  // Make the rename itself durable; failure here loses nothing already written.
  const fs::path parent = fs::path(path).parent_path();
  const int dir = ::open(parent.empty() ? "." : parent.c_str(), O_RDONLY | O_DIRECTORY);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
}

}  // namespace dsag::core
