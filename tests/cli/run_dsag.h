// Runs the dsag binary as a subprocess and captures what it prints.
#pragma once

#include <string>
#include <vector>

namespace dsag::testing {

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs `dsag args...` (no shell: arguments are passed as they are).
CommandResult RunDsag(const std::vector<std::string>& args);

// A fresh empty folder under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

}  // namespace dsag::testing
