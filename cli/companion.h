// The executables behind `dsag` (see cli/main.cc): which one holds a command,
// and how the front end hands a command over to it.
#pragma once

#include <string>

namespace dsag::cli {

// kCore holds every command that needs neither libtorch nor OpenCV.
enum class Companion { kCore, kRender, kTorch };

// File name of a companion: "dsag-core", "dsag-render", "dsag-torch".
const char* CompanionName(Companion c);

// Path of a companion: beside the running executable, or in
// $DSAG_LIBEXEC_DIR when that is set (for installs that keep companions
// elsewhere).
std::string CompanionPath(Companion c);

// Replaces this process with `companion <argv[0]> <argv[1..]>` (argv[0] is the
// command's name). Returns only on failure, with exit code 2 and a message
// naming the path it tried.
int ExecCompanion(Companion c, int argc, char** argv);

}  // namespace dsag::cli
