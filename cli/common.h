// Helpers every command shares: threads, logging, exit codes, JSON output.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace dsag::cli {

// 3: a score regressed against its baseline (dsag metrics score --baseline).
enum ExitCode { kExitOk = 0, kExitBadInput = 1, kExitInternal = 2, kExitRegression = 3 };

// Flags every command takes.
struct CommonOptions {
  int threads = 0;     // 0: all cores.
  int verbosity = 0;   // -v: debug logs.
  bool quiet = false;  // -q: warnings and errors only.
};

void AddCommonOptions(CLI::App* app, CommonOptions* options);

// A whole number >= `min`, with a message naming the value (CLI11's
// NonNegativeNumber prints DBL_MAX as its bound).
CLI::Validator WholeAtLeast(long long min);

// The most threads a command uses: 4 x the cores; a larger --threads is capped
// with a warning.
int MaxThreads();

// A function Runtime calls with the thread count, for libraries only some
// executables link (dsag-torch sets libtorch's threads through it).
void SetThreadsHook(void (*hook)(int));

// Applies the thread count to oneTBB and libtorch for the lifetime of the
// object and sets up logging. Create it after parsing.
class Runtime {
 public:
  explicit Runtime(const CommonOptions& options);
  ~Runtime();
  int threads() const { return threads_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int threads_ = 1;
};

// Parses argv into `app` and runs `body`, mapping errors to exit codes:
// CLI11 parse errors and InputError/UsageError -> 1, anything else -> 2.
int RunCommand(CLI::App& app, int argc, char** argv, const std::function<int()>& body);

// The command line as one string, for provenance, without --threads and the
// flags in `omit` that do not change the output: "--flag" alone, "--flag="
// with its value (e.g. prep's --resume and --stop-after=).
std::string CommandLine(int argc, char** argv, const std::vector<std::string>& omit = {});

// Creates `dir` (and its parents) for a command's outputs; UsageError naming
// `option` when it cannot, e.g. because a file is in the way.
void MakeOutputFolder(const std::string& dir, const char* option);

// A number for JSON, which has no NaN or infinity: those become null.
nlohmann::ordered_json JsonNumber(double value);

// Prints a JSON object on stdout (indent 2, newline).
void PrintJson(const nlohmann::json& json);
void PrintJson(const nlohmann::ordered_json& json);

// A command's summary on stdout: with --json the object itself (one JSON
// document), else a short text of `title` and one "key  value" line per
// field (an object's fields on one line, "name value, ...").
void PrintSummary(const nlohmann::ordered_json& summary, bool json, const std::string& title);
// --json on a command whose stdout is a summary: "Print the summary as one JSON object".
void AddJsonFlag(CLI::App* app, bool* json);

std::string DsagVersion();
std::string GitSha();

}  // namespace dsag::cli
