// dsag validate FILE...: full integrity check; exit 0 only when every file is sound.
#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "formats/dataset.h"

namespace dsag::cli {

int RunValidate(int argc, char** argv) {
  CLI::App app("Check dataset files: schema, checksums, finite values, index consistency",
               "dsag validate");
  CommonOptions common;
  std::vector<std::string> paths;
  bool json = false;
  AddCommonOptions(&app, &common);
  app.add_option("files", paths, "dsag .h5 files")->required();
  app.add_flag("--json", json,
               "Print one JSON object: {\"ok\": all sound, \"files\": {PATH: {\"ok\", \"problems\"}}}");
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    bool all_ok = true;
    // One document on stdout, however many files.
    nlohmann::ordered_json files = nlohmann::ordered_json::object();
    for (const auto& path : paths) {
      const auto report = formats::ValidateDataset(path);
      all_ok = all_ok && report.ok;
      if (json)
        files[path] = {{"ok", report.ok}, {"problems", report.problems}};
      else
        (report.ok ? std::cout : std::cerr) << report.Summary() << "\n";
    }
    if (json) PrintJson(nlohmann::ordered_json{{"ok", all_ok}, {"files", files}});
    return all_ok ? kExitOk : kExitBadInput;
  });
}

}  // namespace dsag::cli
