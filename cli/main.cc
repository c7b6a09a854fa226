// dsag <command> [options]: one front end for users, three executables
// underneath so that a command loads only the libraries it uses.
//
//   dsag         the front end: links nothing but the C++ runtime, prints the
//                command list, and hands every command to its executable
//   dsag-core    every command that needs neither libtorch nor OpenCV
//                (inspect, validate, synth, prep, merge, compare, refine,
//                metrics mmd|fid|diversity): HDF5, Ceres, TBB, OpenBLAS
//   dsag-render  render (OpenCV's video and image codecs)
//   dsag-torch   version, demo, classifier (libtorch, and OpenCV for charts)
//
// The front end runs a command by exec'ing the executable that lies beside it
// (same folder, git-style), with the same arguments, so the user sees one
// program. Each binary compiles this file with DSAG_CLI_ROLE naming which
// commands it holds; see docs/DEVELOPING.md.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/companion.h"

#ifndef DSAG_CLI_ROLE
#error "DSAG_CLI_ROLE must be set (front, render or torch)"
#endif
#define DSAG_ROLE_front 1
#define DSAG_ROLE_core 2
#define DSAG_ROLE_render 3
#define DSAG_ROLE_torch 4
#define DSAG_CAT2(a, b) a##b
#define DSAG_CAT(a, b) DSAG_CAT2(a, b)
#define DSAG_ROLE DSAG_CAT(DSAG_ROLE_, DSAG_CLI_ROLE)
#if DSAG_ROLE == DSAG_ROLE_torch
#include <malloc.h>

#include "cli/common.h"
#include "model/torch_runtime.h"
#endif

namespace {

using dsag::cli::Companion;

struct Command {
  const char* name;
  Companion home;  // the executable that holds it
  int (*run)(int, char**);  // null where this executable is not its home
  const char* help;
  // A subcommand that needs libtorch: `dsag <name> ... <it> ...` runs in
  // dsag-torch, which holds the whole command too (so a misread token only
  // costs libtorch's start-up, never a wrong result).
  const char* torch_subcommand = nullptr;
};

#if DSAG_ROLE == DSAG_ROLE_core
#define DSAG_CORE(f) &dsag::cli::f
#else
#define DSAG_CORE(f) nullptr
#endif
#if DSAG_ROLE == DSAG_ROLE_render
#define DSAG_RENDER(f) &dsag::cli::f
#else
#define DSAG_RENDER(f) nullptr
#endif
#if DSAG_ROLE == DSAG_ROLE_torch
#define DSAG_TORCH(f) &dsag::cli::f
#else
#define DSAG_TORCH(f) nullptr
#endif
#if DSAG_ROLE == DSAG_ROLE_core || DSAG_ROLE == DSAG_ROLE_torch
#define DSAG_CORE_AND_TORCH(f) &dsag::cli::f
#else
#define DSAG_CORE_AND_TORCH(f) nullptr
#endif

const std::vector<Command>& Commands() {
  static const std::vector<Command> kCommands = {
      {"version", Companion::kTorch, DSAG_TORCH(RunVersion),
       "versions of dsag and its libraries; threads; device"},
      {"inspect", Companion::kCore, DSAG_CORE(RunInspect),
       "summary of a dataset file (classes, splits, lengths)"},
      {"validate", Companion::kCore, DSAG_CORE(RunValidate),
       "full integrity check of a dataset file"},
      {"topology", Companion::kCore, DSAG_CORE(RunTopology),
       "joint names and parents of smplh52 | smplx55 | smpl24 | ntu25 | h36m32"},
      {"render", Companion::kRender, DSAG_RENDER(RunRender),
       "videos (MP4, GIF) and contact sheets (PNG, SVG) of sequences"},
      {"synth", Companion::kCore, DSAG_CORE(RunSynth),
       "synthetic NTU-style corpus in ExPose/VIBE layouts + truth"},
      {"prep", Companion::kCore, DSAG_CORE(RunPrep),
       "ExPose/VIBE outputs -> tracked, filtered, refined dataset"},
      {"import", Companion::kCore, DSAG_CORE(RunImport),
       "NTU Kinect .skeleton, AMASS, HumanAct12, Human3.6M -> dataset"},
      {"merge", Companion::kCore, DSAG_CORE(RunMerge),
       "join prep --shard outputs into one dataset"},
      {"compare", Companion::kCore, DSAG_CORE(RunCompare),
       "a dataset against a reference (mpjpe, accel, actors)"},
      {"refine", Companion::kCore, DSAG_CORE(RunRefine),
       "re-refine a dataset (temporal smoothness, single-axis fingers)"},
      {"export", Companion::kCore, DSAG_CORE(RunExport),
       "a dataset as NumPy npz, HumanML3D joints, BVH or a pyskl pickle"},
      {"classifier", Companion::kTorch, DSAG_TORCH(RunClassifier),
       "describe | train | eval | features | import | export: the skeleton classifier"},
      {"train", Companion::kTorch, DSAG_TORCH(RunTrain),
       "train the DSAG generator on a dataset"},
      {"generate", Companion::kTorch, DSAG_TORCH(RunGenerate),
       "sample a trained generator -> generated set (.h5)"},
      {"export-model", Companion::kTorch, DSAG_TORCH(RunExportModel),
       "a generator checkpoint as a plain PyTorch state_dict"},
      {"metrics", Companion::kCore, DSAG_CORE_AND_TORCH(RunMetrics),
       "score | table | mmd | fid | diversity: scores of a generated set", "score"},
      {"demo", Companion::kTorch, DSAG_TORCH(RunDemo),
       "the whole chain on a built-in synthetic corpus"},
  };
  return kCommands;
}

void PrintUsage(std::FILE* out) {
  std::fprintf(out, "usage: dsag <command> [options]\n\ncommands:\n");
  for (const auto& c : Commands()) std::fprintf(out, "  %-12s %s\n", c.name, c.help);
  std::fprintf(out, "\n'dsag <command> --help' describes a command's options.\n");
}

int Run(const Command& c, int argc, char** argv) {
  // argv[0] is the command's name from here on.
#if DSAG_ROLE != DSAG_ROLE_torch && defined(DSAG_TORCH_COMPANION)
  if (c.torch_subcommand != nullptr)
    for (int k = 1; k < argc; ++k)
      if (std::strcmp(argv[k], c.torch_subcommand) == 0)
        return dsag::cli::ExecCompanion(Companion::kTorch, argc, argv);
#endif
  if (c.run != nullptr) return c.run(argc, argv);
  return dsag::cli::ExecCompanion(c.home, argc, argv);
}

const Command* Find(const std::string& name) {
  for (const auto& c : Commands())
    if (name == c.name) return &c;
  return nullptr;
}

}  // namespace

int main(int argc, char** argv) {
#if DSAG_ROLE == DSAG_ROLE_torch
  // libtorch allocates and frees activations of tens of MB every layer.
  // glibc serves those with fresh mmaps (and trims freed heap), so every
  // layer faulted in zeroed pages again: 85% of CTR-GCN inference time here
  // was page faults in the kernel. Keep large blocks in the heap instead.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 64 << 20);
  dsag::cli::SetThreadsHook(&dsag::model::SetTorchThreads);
#endif
  if (argc < 2) {
    PrintUsage(stderr);
    return 1;
  }
  const std::string name = argv[1];
  if (name == "-h" || name == "--help" || name == "help") {
    PrintUsage(stdout);
    return 0;
  }
  if (name == "--version") {
    static char version[] = "version";
    argv[1] = version;
    return Run(*Find("version"), argc - 1, argv + 1);
  }
  if (const Command* c = Find(name)) return Run(*c, argc - 1, argv + 1);
  std::fprintf(stderr, "dsag: unknown command '%s'\n\n", name.c_str());
  PrintUsage(stderr);
  return 1;
}
