// Runs the dsag binary as a subprocess and captures what it prints.
#pragma once

#include <string>
#include <vector>

#include "tests/support/test_files.h"

namespace dsag::testing {

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs `dsag args...` (no shell: arguments are passed as they are).
CommandResult RunDsag(const std::vector<std::string>& args);

}  // namespace dsag::testing
