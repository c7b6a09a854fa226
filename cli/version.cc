// dsag version: dsag and every library it was built with; threads; device.
#include <H5public.h>
#include <ceres/version.h>
#include <fmt/core.h>
#include <spdlog/version.h>
#include <tbb/version.h>
#include <yaml-cpp/yaml.h>
#include <zlib.h>
#include <opencv2/core/version.hpp>

#include <Eigen/Core>
#include <iostream>

#include "cli/commands.h"
#include "cli/common.h"
#include "model/torch_runtime.h"

namespace dsag::cli {

nlohmann::ordered_json VersionInfo(int threads) {
  unsigned h5_major = 0, h5_minor = 0, h5_release = 0;
  H5get_libversion(&h5_major, &h5_minor, &h5_release);
  return {
      {"dsag", DsagVersion()},
      {"git_sha", GitSha()},
      {"ceres", CERES_VERSION_STRING},
      {"hdf5", fmt::format("{}.{}.{}", h5_major, h5_minor, h5_release)},
      {"libtorch", model::TorchVersion()},
      {"opencv", CV_VERSION},
      {"eigen",
       fmt::format("{}.{}.{}", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION)},
      {"tbb", TBB_runtime_version()},
      {"spdlog", fmt::format("{}.{}.{}", SPDLOG_VER_MAJOR, SPDLOG_VER_MINOR, SPDLOG_VER_PATCH)},
      {"fmt",
       fmt::format("{}.{}.{}", FMT_VERSION / 10000, FMT_VERSION / 100 % 100, FMT_VERSION % 100)},
      {"zlib", zlibVersion()},
      {"threads", threads},
      {"torch_threads", model::TorchThreads()},
      {"device", model::TorchDevices()},
  };
}

int RunVersion(int argc, char** argv) {
  CLI::App app("Print the versions of dsag and the libraries it was built with", "dsag version");
  CommonOptions common;
  bool json = false;
  AddCommonOptions(&app, &common);
  app.add_flag("--json", json, "Print one JSON object");
  return RunCommand(app, argc, argv, [&] {
    Runtime runtime(common);
    const nlohmann::ordered_json info = VersionInfo(runtime.threads());
    if (json) {
      PrintJson(info);
    } else {
      for (const auto& [key, value] : info.items())
        std::cout << fmt::format("{:<14} {}\n", key,
                                 value.is_string() ? value.get<std::string>() : value.dump());
    }
    return kExitOk;
  });
}

}  // namespace dsag::cli
