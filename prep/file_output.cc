#include "prep/file_output.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "core/error.h"

namespace dsag::prep {

void WritePlainFile(const std::string& path, const std::vector<uint8_t>& bytes) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr)
    throw core::InputError(path, "", std::string("cannot create: ") + std::strerror(errno));
  const bool written =
      bytes.empty() || std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const int err = errno;
  if (std::fclose(f) != 0 || !written) {
    std::remove(path.c_str());
    throw core::InputError(path, "", std::string("write failed: ") + std::strerror(err));
  }
}

void MakeDirectories(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) throw core::InputError(path, "", "cannot create folder: " + ec.message());
}

}  // namespace dsag::prep
