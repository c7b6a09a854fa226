#include "cli/common.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <spdlog/spdlog.h>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <iostream>

#include "core/error.h"
#include "core/logging.h"
#include "core/version.h"

namespace dsag::cli {

namespace {
void (*g_threads_hook)(int) = nullptr;
}  // namespace

void SetThreadsHook(void (*hook)(int)) { g_threads_hook = hook; }

CLI::Validator WholeAtLeast(long long min) {
  return CLI::Validator(
      [min](const std::string& text) -> std::string {
        char* end = nullptr;
        errno = 0;
        const long long n = std::strtoll(text.c_str(), &end, 10);
        if (end == text.c_str() || *end != '\0' || errno == ERANGE || n < min)
          return "expected a whole number >= " + std::to_string(min) + ", found '" + text + "'";
        return "";
      },
      "");
}

int MaxThreads() { return 4 * std::max(1, tbb::info::default_concurrency()); }

struct Runtime::Impl {
  std::unique_ptr<tbb::global_control> control;
};

void AddCommonOptions(CLI::App* app, CommonOptions* options) {
  // --help shows every option's default value.
  app->option_defaults()->always_capture_default();
  app->add_option("--threads", options->threads,
                  "Worker threads (0: all cores; at most " + std::to_string(MaxThreads()) +
                      ", 4 x cores)")
      ->check(WholeAtLeast(0));
  app->add_flag("-v,--verbose", options->verbosity, "More log output (repeatable)");
  app->add_flag("-q,--quiet", options->quiet, "Only warnings and errors");
}

Runtime::Runtime(const CommonOptions& options) : impl_(new Impl) {
  // Logs go to stderr: stdout carries only a command's results (JSON, text).
  core::SetupLogging(options.quiet ? -1 : options.verbosity);
  threads_ = options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  if (threads_ > MaxThreads()) {
    // More threads than 4 x cores only add switching (1,300 threads ran for
    // minutes where 2 took a second).
    spdlog::warn("--threads {}: capped at {} (4 x {} cores)", threads_, MaxThreads(),
                 tbb::info::default_concurrency());
    threads_ = MaxThreads();
  }
  impl_->control =
      std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads_);
  if (g_threads_hook != nullptr) g_threads_hook(threads_);
}

Runtime::~Runtime() = default;

int RunCommand(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitBadInput;
  }
  try {
    return body();
  } catch (const core::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const core::UsageError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const core::PeerError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitInternal;
  } catch (const core::EnvironmentError& e) {
    // The machine failed, not the input: exit 2; the previous output is intact.
    std::cerr << "error: " << e.what() << "; a previous complete output is intact: free space (or fix the device) and run "
                 "again (prep, train: with --resume to keep finished work)\n";
    return kExitInternal;
  } catch (const std::exception& e) {
    std::cerr << "internal error: " << e.what() << "\n";
    return kExitInternal;
  }
}

std::string CommandLine(int argc, char** argv, const std::vector<std::string>& omit) {
  // --threads never changes a result (every command is deterministic in its
  // thread count), so it is left out: outputs of runs that differ only in
  // threads stay byte-identical.
  std::vector<std::string> flags = omit;
  flags.push_back("--threads=");
  std::string out = "dsag";
  for (int i = 0; i < argc; ++i) {
    const std::string arg = argv[i];
    bool skip = false;
    for (const std::string& f : flags) {
      if (!f.empty() && f.back() == '=') {  // A flag with a value.
        const std::string bare = f.substr(0, f.size() - 1);
        if (arg == bare && i + 1 < argc) {
          ++i;
          skip = true;
        } else if (arg.rfind(f, 0) == 0) {
          skip = true;
        }
      } else if (arg == f) {
        skip = true;
      }
      if (skip) break;
    }
    if (skip) continue;
    out += ' ';
    out += arg;
  }
  return out;
}

void MakeOutputFolder(const std::string& dir, const char* option) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw core::UsageError(std::string(option) + " " + dir + ": cannot make this folder (" +
                           (ec ? ec.message() : std::string("a file is in the way")) + ")");
}

nlohmann::ordered_json JsonNumber(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

void PrintJson(const nlohmann::json& json) { std::cout << json.dump(2) << "\n"; }
void PrintJson(const nlohmann::ordered_json& json) { std::cout << json.dump(2) << "\n"; }

namespace {

std::string SummaryValue(const nlohmann::ordered_json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) {
    char buffer[64];
    std::snprintf(buffer, sizeof(buffer), "%.4g", v.get<double>());
    return buffer;
  }
  if (v.is_object()) {
    std::string out;
    for (const auto& [key, item] : v.items())
      out += (out.empty() ? "" : ", ") + key + " " + SummaryValue(item);
    return out.empty() ? "none" : out;
  }
  if (v.is_array()) {
    std::string out;
    for (const auto& item : v) out += (out.empty() ? "" : ", ") + SummaryValue(item);
    return out.empty() ? "none" : out;
  }
  return v.dump();
}

}  // namespace

void PrintSummary(const nlohmann::ordered_json& summary, bool json, const std::string& title) {
  if (json) return PrintJson(summary);
  size_t width = 0;
  for (const auto& [key, value] : summary.items()) width = std::max(width, key.size());
  std::string out = title + "\n";
  for (const auto& [key, value] : summary.items())
    out += "  " + key + std::string(width + 2 - key.size(), ' ') + SummaryValue(value) + "\n";
  std::cout << out;
}

void AddJsonFlag(CLI::App* app, bool* json) {
  app->add_flag("--json", *json, "Print the summary as one JSON object (default: text)");
}

std::string DsagVersion() { return core::Version(); }
std::string GitSha() { return core::GitSha(); }

}  // namespace dsag::cli
