// dsag export: a dataset in other tools' files (prep/export.h).
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/output_guard.h"
#include "core/error.h"
#include "prep/export.h"

namespace dsag::cli {

int RunExport(int argc, char** argv) {
  CLI::App app("Write a dataset as NumPy (npz), HumanML3D joints (humanml3d), BVH (bvh) or pyskl (pyskl)",
               "dsag export");
  CommonOptions common;
  std::string in, to, out, split;
  std::vector<std::string> names;
  bool json = false;
  AddCommonOptions(&app, &common);
  app.add_option("--in", in, "Dataset (.h5)")->required()->check(CLI::ExistingFile);
  app.add_option("--to", to,
                 "npz (one archive: joints, lengths, labels, names, classes, splits, fps) or "
                 "humanml3d (one (T,22,3) .npy per actor-sequence + index.csv) or bvh (one "
                 "BVH per actor-sequence: rest offsets, root, ZXY Euler rotations) or pyskl (the "
                 "annotation pickle of pyskl / mmaction2)")
      ->required()
      ->check(CLI::IsMember({"npz", "humanml3d", "bvh", "pyskl"}));
  app.add_option("--out", out, "npz: the .npz file; pyskl: the .pkl file; humanml3d, bvh: a new folder")
      ->required();
  std::string joints;
  app.add_option("--joints", joints,
                 "pyskl: ntu25 picks NTU's 25 Kinect joints from the SMPL joints, so pyskl's "
                 "nturgb+d graph applies (approximate; '': the dataset's joints)")
      ->check(CLI::IsMember({"", "ntu25"}));
  app.add_option("--split", split, "Only this split part, e.g. xsub:test ('': every sequence)");
  app.add_option("--names", names, "Only these sequences (comma-separated)")->delimiter(',');
  AddJsonFlag(&app, &json);
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    const OutputGuard guard({{out, "--out", /*folder=*/to == "humanml3d" || to == "bvh"}},
                            {{in, "--in"}});
    if (!joints.empty() && to != "pyskl") throw core::UsageError("--joints is for --to pyskl");
    prep::ExportSelection selection;
    if (!split.empty()) selection.split = formats::ParseSplit(split, "--split");
    selection.names = names;
    const prep::ExportReport r = to == "npz"         ? prep::ExportNpz(in, out, selection)
                                 : to == "humanml3d" ? prep::ExportHumanMl3d(in, out, selection)
                                 : to == "pyskl"     ? prep::ExportPyskl(in, out, selection, joints)
                                                     : prep::ExportBvh(in, out, selection);
    PrintSummary(nlohmann::ordered_json{{"in", in},
                                        {"to", to},
                                        {"out", out},
                                        {"sequences", r.sequences},
                                        {"frames", r.frames},
                                        {"files", r.files},
                                        {"bytes", r.bytes}},
                 json, "dsag export: " + in + " -> " + out + " (" + to + ")");
    return kExitOk;
  });
}

}  // namespace dsag::cli
