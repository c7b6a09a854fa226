// Files for tests: committed fixtures and scratch folders.
#pragma once

#include <stdlib.h>

#include <cstdlib>
#include <filesystem>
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

}  // namespace dsag::testing
