// dsag inspect FILE: counts per class and split, lengths, fps, provenance.
#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "formats/dataset_summary.h"

namespace dsag::cli {
namespace {

nlohmann::ordered_json ToJson(const formats::DatasetSummary& s) {
  nlohmann::ordered_json j;
  j["path"] = s.path;
  j["source"] = s.provenance.source;
  j["dsag_version"] = s.provenance.dsag_version;
  j["git_sha"] = s.provenance.git_sha;
  j["created_utc"] = s.provenance.created_utc;
  j["command_line"] = s.provenance.command_line;
  j["skeleton"] = s.skeleton;
  j["num_joints"] = s.num_joints;
  j["num_sequences"] = s.num_sequences;
  j["total_frames"] = s.total_frames;
  j["max_actors"] = s.max_actors;
  j["has_rotations"] = s.has_rotations;
  j["lengths"] = {{"min", s.lengths.min},
                  {"median", s.lengths.median},
                  {"mean", s.lengths.mean},
                  {"max", s.lengths.max}};
  for (const auto& [fps, n] : s.fps) j["fps"][formats::FpsKey(fps)] = n;
  for (const auto& [p, n] : s.actors) j["actors"][std::to_string(p)] = n;
  // The classes present; the class table's empty ones are counted.
  j["num_classes"] = s.class_names.size();
  j["classes"] = nlohmann::ordered_json::array();
  int64_t empty = 0;
  for (size_t c = 0; c < s.class_names.size(); ++c) {
    if (s.per_class[c] == 0) {
      ++empty;
      continue;
    }
    nlohmann::ordered_json k = {{"label", c},
                                {"name", s.class_names[c]},
                                {"source_id", s.class_source_ids[c]},
                                {"sequences", s.per_class[c]}};
    for (const auto& [name, table] : s.splits)
      k["splits"][name] = {{"train", table[c][0]}, {"test", table[c][1]}};
    j["classes"].push_back(k);
  }
  j["empty_classes"] = empty;
  for (const auto& [name, t] : formats::SplitTotals(s))
    j["split_totals"][name] = {{"train", t[0]}, {"test", t[1]},
                               {"unassigned", s.num_sequences - t[0] - t[1]}};
  j["columns"] = s.columns;
  j["rejects"] = {{"total", s.num_rejects}, {"by_reason", s.rejects_by_reason}};
  return j;
}

}  // namespace

int RunInspect(int argc, char** argv) {
  CLI::App app("Summarise a dsag dataset file: classes, splits, lengths, provenance",
               "dsag inspect");
  CommonOptions common;
  std::string path;
  bool json = false;
  AddCommonOptions(&app, &common);
  app.add_option("file", path, "A dsag .h5 dataset or generated set")->required();
  app.add_flag("--json", json, "Print one JSON object");
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    const formats::DatasetReader reader(path);
    const auto summary = formats::Summarize(reader);
    if (json)
      PrintJson(ToJson(summary));
    else
      std::cout << formats::FormatSummary(summary);
    return kExitOk;
  });
}

}  // namespace dsag::cli
