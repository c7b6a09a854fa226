// dsag <command> [options]: a table of commands, each a thin Run* function.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cli/commands.h"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* help;
};

const std::vector<Command>& Commands() {
  static const std::vector<Command> kCommands = {
      {"version", &dsag::cli::RunVersion, "versions of dsag and its libraries; threads; device"},
      {"inspect", &dsag::cli::RunInspect, "summary of a dataset file (classes, splits, lengths)"},
      {"validate", &dsag::cli::RunValidate, "full integrity check of a dataset file"},
      {"render", &dsag::cli::RunRender, "sequences as MP4 videos or contact-sheet PNGs"},
      {"synth", &dsag::cli::RunSynth, "synthetic NTU-style corpus in ExPose/VIBE layouts + truth"},
      {"prep", &dsag::cli::RunPrep, "ExPose/VIBE outputs -> tracked, filtered, refined dataset"},
      {"merge", &dsag::cli::RunMerge, "join prep --shard outputs into one dataset"},
      {"compare", &dsag::cli::RunCompare, "a dataset against a reference (mpjpe, accel, actors)"},
      {"refine", &dsag::cli::RunRefine,
       "re-refine a dataset (temporal smoothness, single-axis fingers)"},
      {"metrics", &dsag::cli::RunMetrics, "mmd | fid | diversity on plain arrays"},
      {"demo", &dsag::cli::RunDemo, "the whole chain on a built-in synthetic corpus"},
  };
  return kCommands;
}

void PrintUsage(std::FILE* out) {
  std::fprintf(out, "usage: dsag <command> [options]\n\ncommands:\n");
  for (const auto& c : Commands()) std::fprintf(out, "  %-10s %s\n", c.name, c.help);
  std::fprintf(out, "\n'dsag <command> --help' describes a command's options.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    PrintUsage(stderr);
    return 1;
  }
  const std::string name = argv[1];
  if (name == "-h" || name == "--help" || name == "help") {
    PrintUsage(stdout);
    return 0;
  }
  if (name == "--version") return dsag::cli::RunVersion(1, argv + 1);
  for (const auto& c : Commands())
    if (name == c.name) return c.run(argc - 1, argv + 1);
  std::fprintf(stderr, "dsag: unknown command '%s'\n\n", name.c_str());
  PrintUsage(stderr);
  return 1;
}
