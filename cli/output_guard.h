// The one guard every command that writes takes before any work
// (docs/DEVELOPING.md, "Writers"):
//  - no output path is empty;
//  - no output is an input file or lies inside an input folder, and no input
//    lies inside an output folder the command replaces (links resolved);
//  - an exclusive lock `<out>.lock` per output, so two runs never write one
//    path: a second writer fails at once naming the holder's pid.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace dsag::cli {

struct GuardedOutput {
  std::string path;
  std::string option;   // "--out", for messages.
  bool folder = false;  // A folder of outputs (a run, a report), else one file.
};

struct GuardedInput {
  std::string path;    // A file or a folder; "" is skipped.
  std::string option;  // "--in", for messages.
  // An output equal to this input is an atomic in-place rewrite
  // (refine --in X --out X), not a mistake.
  bool may_be_rewritten = false;
};

class OutputGuard {
 public:
  // Checks, then locks every output in order. UsageError (exit 1) for a
  // refused path or a held lock; nothing is created but the lock files,
  // which the destructor removes.
  OutputGuard(std::vector<GuardedOutput> outputs, std::vector<GuardedInput> inputs);
  ~OutputGuard();
  OutputGuard(const OutputGuard&) = delete;
  OutputGuard& operator=(const OutputGuard&) = delete;

 private:
  struct Lock;
  std::vector<std::unique_ptr<Lock>> locks_;
};

// The checks alone ("" when the paths are acceptable, else the reason).
std::string CheckOutputPaths(const std::vector<GuardedOutput>& outputs,
                             const std::vector<GuardedInput>& inputs);

// The lock file of an output path: `<path>.lock` (a trailing '/' dropped).
std::string LockPathOf(const std::string& output);

}  // namespace dsag::cli
