#include "core/logging.h"

#include <exception>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>

#include <fmt/format.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "core/error.h"

namespace dsag::core {

void SetupLogging(int verbosity) {
  auto logger = spdlog::get("dsag");
  if (!logger) logger = spdlog::stderr_color_mt("dsag");
  spdlog::set_default_logger(logger);
  spdlog::level::level_enum level = spdlog::level::info;
  if (verbosity < 0) level = spdlog::level::warn;
  if (verbosity == 1) level = spdlog::level::debug;
  if (verbosity >= 2) level = spdlog::level::trace;
  logger->set_level(level);
  logger->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%^%l%$] %v");
  // Warnings must reach the terminal even if the process dies right after.
  logger->flush_on(spdlog::level::warn);
}

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const int64_t s = static_cast<int64_t>(std::llround(seconds));
  const int64_t h = s / 3600, m = (s / 60) % 60, sec = s % 60;
  if (h > 0) return fmt::format("{}:{:02d}:{:02d}", h, m, sec);
  return fmt::format("{}:{:02d}", m, sec);
}

std::string ProgressBarOptions::Check() const {
  if (total < 0) return "total must be >= 0, found " + std::to_string(total);
  if (!(log_interval_s > 0)) return "log_interval_s must be positive";
  if (!(redraw_interval_s > 0)) return "redraw_interval_s must be positive";
  return "";
}

ProgressBar::ProgressBar(ProgressBarOptions options)
    : options_(std::move(options)), start_(Clock::now()), uncaught_at_start_(std::uncaught_exceptions()) {
  const std::string reason = options_.Check();
  if (!reason.empty()) throw UsageError("ProgressBarOptions: " + reason);
  total_ = options_.total;
  mode_ = options_.mode;
  if (mode_ == ProgressBarOptions::Mode::kAuto)
    mode_ =
        isatty(fileno(stderr)) ? ProgressBarOptions::Mode::kBar : ProgressBarOptions::Mode::kLog;
  if (options_.stream == nullptr) options_.stream = &std::cerr;
  next_report_s_ = mode_ == ProgressBarOptions::Mode::kLog ? options_.log_interval_s : 0.0;
}

ProgressBar::~ProgressBar() {
  if (std::uncaught_exceptions() > uncaught_at_start_) {
    finished_ = true;  // unwinding: the error says what happened
    return;
  }
  Finish();
}

double ProgressBar::Elapsed() const {
  return std::chrono::duration<double>(Clock::now() - start_).count();
}

void ProgressBar::Increment(int64_t n) {
  count_ += n;
  MaybeReport();
}

void ProgressBar::IncrementExtra(int64_t n) {
  extra_ += n;
  MaybeReport();
}

void ProgressBar::SetTotal(int64_t total) { total_ = std::max<int64_t>(total, 0); }

void ProgressBar::SetNote(std::string note) {
  std::lock_guard<std::mutex> lock(note_mutex_);
  note_ = std::move(note);
}

std::string ProgressBar::Render() const {
  const int64_t n = count_.load();
  const int64_t total = total_.load();
  const double elapsed = Elapsed();
  const double rate = elapsed > 0 ? n / elapsed : 0.0;
  std::string line = options_.label + " " + std::to_string(n);
  if (total > 0) {
    line += fmt::format("/{} {:.1f}%", total, 100.0 * n / total);
  }
  line += fmt::format(" {:.1f}/s", rate);
  if (total > 0) {
    const double eta = rate > 0 ? (total - n) / rate : -1.0;
    line += " ETA " + FormatDuration(n >= total ? 0.0 : eta);
  } else {
    line += " elapsed " + FormatDuration(elapsed);
  }
  if (!options_.extra_name.empty())
    line += fmt::format(" {} {}", options_.extra_name, extra_.load());
  std::lock_guard<std::mutex> lock(note_mutex_);
  if (!note_.empty()) line += " " + note_;
  return line;
}

void ProgressBar::MaybeReport() {
  if (mode_ == ProgressBarOptions::Mode::kOff || finished_.load()) return;
  const double now = Elapsed();
  if (now < next_report_s_.load()) return;
  // A thread that finds another one reporting moves on instead of waiting.
  std::unique_lock<std::mutex> lock(draw_mutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_.load() || now < next_report_s_.load()) return;
  next_report_s_ = now + (mode_ == ProgressBarOptions::Mode::kLog ? options_.log_interval_s
                                                                  : options_.redraw_interval_s);
  Report(false);
}

// Called with draw_mutex_ held.
void ProgressBar::Report(bool final_report) {
  const std::string line = Render();
  if (mode_ == ProgressBarOptions::Mode::kLog) {
    spdlog::info("{}", line);
  } else if (mode_ == ProgressBarOptions::Mode::kBar) {
    std::ostream& out = *options_.stream;
    // Pad with spaces to wipe a longer previous line.
    const size_t pad = last_width_ > line.size() ? last_width_ - line.size() : 0;
    out << '\r' << line << std::string(pad, ' ');
    if (final_report) out << '\n';
    out.flush();
    last_width_ = line.size();
  }
}

void ProgressBar::Finish() {
  if (finished_.exchange(true)) return;
  if (mode_ == ProgressBarOptions::Mode::kOff) return;
  std::lock_guard<std::mutex> lock(draw_mutex_);
  Report(true);
}

}  // namespace dsag::core
