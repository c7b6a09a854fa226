// dsag topology [NAME] [--json | --markdown]: the joints of a skeleton, from
// core's own tables (docs/TOPOLOGY.md is this command's --markdown output).
#include <algorithm>
#include <iostream>
#include <string>

#include "cli/commands.h"
#include "cli/common.h"
#include "core/error.h"
#include "core/skeleton.h"

namespace dsag::cli {
namespace {

constexpr core::Topology kTopologies[] = {core::Topology::kSmplh52, core::Topology::kSmplx55,
                                          core::Topology::kSmpl24, core::Topology::kNtu25,
                                          core::Topology::kH36m32};

std::string Part(const core::Skeleton& s, int j) {
  if (std::find(s.hand_joints.begin(), s.hand_joints.end(), j) != s.hand_joints.end())
    return "hand";
  return "body";
}

nlohmann::ordered_json Json(const core::Skeleton& s) {
  nlohmann::ordered_json joints = nlohmann::ordered_json::array();
  for (int j = 0; j < s.num_joints(); ++j)
    joints.push_back({{"index", j},
                      {"name", s.names[j]},
                      {"parent", s.parents[j]},
                      {"parent_name", s.parents[j] < 0 ? "" : s.names[s.parents[j]]},
                      {"part", Part(s, j)}});
  return {{"topology", s.Id()},
          {"num_joints", s.num_joints()},
          {"body_joints", s.body_joints.size()},
          {"hand_joints", s.hand_joints.size()},
          {"left_wrist", s.left_wrist},
          {"right_wrist", s.right_wrist},
          {"joints", joints}};
}

std::string Markdown(const core::Skeleton& s) {
  std::string out = "## " + s.Id() + "\n\n" + std::to_string(s.num_joints()) + " joints (" +
                    std::to_string(s.body_joints.size()) + " body, " +
                    std::to_string(s.hand_joints.size()) + " finger); wrists " +
                    std::to_string(s.left_wrist) + " (left) and " + std::to_string(s.right_wrist) +
                    " (right).\n\n| index | name | parent | part |\n|---:|---|---|---|\n";
  for (int j = 0; j < s.num_joints(); ++j) {
    const int p = s.parents[j];
    out += "| " + std::to_string(j) + " | " + s.names[j] + " | " +
           (p < 0 ? std::string("— (root)") : std::to_string(p) + " " + s.names[p]) + " | " +
           Part(s, j) + " |\n";
  }
  return out;
}

std::string Text(const core::Skeleton& s) {
  std::string out = s.Id() + ": " + std::to_string(s.num_joints()) + " joints\n";
  char line[160];
  for (int j = 0; j < s.num_joints(); ++j) {
    const int p = s.parents[j];
    std::snprintf(line, sizeof(line), "  %3d  %-22s parent %3d %-22s %s\n", j, s.names[j].c_str(),
                  p, p < 0 ? "(root)" : s.names[p].c_str(), Part(s, j).c_str());
    out += line;
  }
  return out;
}

}  // namespace

int RunTopology(int argc, char** argv) {
  CLI::App app("Joint names, parents and parts of a skeleton topology (all of them without NAME)",
               "dsag topology");
  CommonOptions common;
  std::string name;
  bool json = false, markdown = false;
  AddCommonOptions(&app, &common);
  app.add_option("NAME", name, "smplh52 | smplx55 | smpl24 | ntu25 | h36m32 (default: all)");
  app.add_flag("--json", json, "Print one JSON object");
  app.add_flag("--markdown", markdown, "Markdown tables (docs/TOPOLOGY.md)");
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    if (json && markdown) throw core::UsageError("give one of --json and --markdown");
    std::vector<core::Skeleton> skeletons;
    if (name.empty()) {
      for (core::Topology t : kTopologies) skeletons.push_back(core::MakeSkeleton(t));
    } else {
      skeletons.push_back(core::SkeletonFromId(name));
    }
    if (json) {
      if (skeletons.size() == 1) {
        PrintJson(Json(skeletons[0]));
      } else {
        nlohmann::ordered_json all = nlohmann::ordered_json::object();
        for (const auto& s : skeletons) all[s.Id()] = Json(s);
        PrintJson(all);
      }
      return kExitOk;
    }
    for (size_t k = 0; k < skeletons.size(); ++k) {
      if (k) std::cout << "\n";
      std::cout << (markdown ? Markdown(skeletons[k]) : Text(skeletons[k]));
    }
    return kExitOk;
  });
}

}  // namespace dsag::cli
