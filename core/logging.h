// Logging setup and a progress bar for long commands (DESIGN.md "Errors,
// logs, progress"). Logs go to stderr through spdlog; stdout stays free for
// a command's results.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <iosfwd>
#include <mutex>
#include <string>

namespace dsag::core {

// Installs the "dsag" stderr logger as spdlog's default. verbosity: < 0
// warnings and errors only, 0 info, 1 debug, >= 2 trace. Safe to call again
// (the level changes).
void SetupLogging(int verbosity);

// "m:ss" below an hour, "h:mm:ss" above, "--:--" for a negative or
// non-finite duration (unknown).
std::string FormatDuration(double seconds);

struct ProgressBarOptions {
  enum class Mode {
    kAuto,  // kBar when stderr is a terminal, else kLog.
    kBar,   // Redraw one line in place on `stream`.
    kLog,   // An info log line every log_interval_s, and one at the end.
    kOff,   // Count only.
  };

  std::string label = "progress";  // Shown first, e.g. the command name.
  int64_t total = 0;               // Expected items; 0 when unknown (no percent, no ETA).
  std::string extra_name;          // Name of the extra counter ("rejects"); empty hides it.
  Mode mode = Mode::kAuto;
  double log_interval_s = 10.0;    // Seconds between log lines in kLog mode.
  double redraw_interval_s = 0.1;  // Seconds between redraws in kBar mode.
  std::ostream* stream = nullptr;  // Where kBar draws; null means std::cerr.

  // Empty when sound, else the reason.
  std::string Check() const;
};

// Counts finished items from any number of threads and reports rate and ETA.
// Increment() is thread-safe and cheap (atomics and a clock read; drawing is
// rate-limited and skipped by a thread that finds another one drawing).
class ProgressBar {
 public:
  // Throws UsageError for invalid options.
  explicit ProgressBar(ProgressBarOptions options);
  // Finishes the bar if Finish() was not called, unless an exception is
  // leaving the scope: a failed command shows its error, not a last
  // progress line before it.
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  void Increment(int64_t n = 1);
  void IncrementExtra(int64_t n = 1);
  // Sets the expected item count once it is known (it starts as
  // options.total); >= 0, 0 for unknown.
  void SetTotal(int64_t total);
  // Text shown after the counts (e.g. the latest loss terms); thread-safe.
  void SetNote(std::string note);
  // Draws or logs the final state once and ends the bar's line; later calls
  // do nothing.
  void Finish();

  int64_t count() const { return count_.load(); }
  int64_t extra() const { return extra_.load(); }
  // The current state as one line, e.g.
  // "prep 120/1000 12.0% 35.2/s ETA 0:25 rejects 3".
  std::string Render() const;

 private:
  using Clock = std::chrono::steady_clock;
  double Elapsed() const;
  void MaybeReport();
  void Report(bool final_report);

  ProgressBarOptions options_;
  ProgressBarOptions::Mode mode_;
  Clock::time_point start_;
  std::atomic<int64_t> count_{0};
  std::atomic<int64_t> extra_{0};
  std::atomic<int64_t> total_{0};
  std::atomic<double> next_report_s_{0.0};
  std::atomic<bool> finished_{false};
  int uncaught_at_start_ = 0;  // std::uncaught_exceptions() when constructed
  std::mutex draw_mutex_;
  size_t last_width_ = 0;  // Guarded by draw_mutex_.
  mutable std::mutex note_mutex_;
  std::string note_;  // Guarded by note_mutex_.
};

}  // namespace dsag::core
