#include "core/logging.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <sstream>
#include <thread>
#include <vector>

#include "core/error.h"

namespace dsag::core {
namespace {

TEST(LoggingTest, FormatsDurations) {
  EXPECT_EQ(FormatDuration(0), "0:00");
  EXPECT_EQ(FormatDuration(65.4), "1:05");
  EXPECT_EQ(FormatDuration(3725), "1:02:05");
  EXPECT_EQ(FormatDuration(-1), "--:--");
  EXPECT_EQ(FormatDuration(std::numeric_limits<double>::infinity()), "--:--");
}

TEST(LoggingTest, SetupLoggingSetsTheLevel) {
  SetupLogging(-1);
  EXPECT_EQ(spdlog::default_logger()->level(), spdlog::level::warn);
  SetupLogging(0);
  EXPECT_EQ(spdlog::default_logger()->level(), spdlog::level::info);
  SetupLogging(2);
  EXPECT_EQ(spdlog::default_logger()->level(), spdlog::level::trace);
  EXPECT_EQ(spdlog::default_logger()->name(), "dsag");
}

TEST(ProgressBarTest, RendersCountsPercentRateEtaAndExtra) {
  ProgressBarOptions o;
  o.label = "prep";
  o.total = 1000;
  o.extra_name = "rejects";
  o.mode = ProgressBarOptions::Mode::kOff;
  ProgressBar bar(o);
  bar.Increment(120);
  bar.IncrementExtra(3);
  const std::string line = bar.Render();
  EXPECT_EQ(line.rfind("prep 120/1000 12.0% ", 0), 0u) << line;
  EXPECT_NE(line.find("/s ETA "), std::string::npos) << line;
  EXPECT_NE(line.find(" rejects 3"), std::string::npos) << line;
  // Unknown total: elapsed time instead of percent and ETA.
  ProgressBarOptions u;
  u.mode = ProgressBarOptions::Mode::kOff;
  ProgressBar open_ended(u);
  open_ended.Increment();
  EXPECT_EQ(open_ended.Render().find('%'), std::string::npos);
  EXPECT_NE(open_ended.Render().find("elapsed"), std::string::npos);
}

TEST(ProgressBarTest, CountsExactlyFromManyThreads) {
  std::ostringstream out;
  ProgressBarOptions o;
  o.label = "work";
  o.total = 4 * 20000;
  o.mode = ProgressBarOptions::Mode::kBar;
  o.stream = &out;
  o.redraw_interval_s = 1e-4;
  {
    ProgressBar bar(o);
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t)
      threads.emplace_back([&bar] {
        for (int i = 0; i < 20000; ++i) {
          bar.Increment();
          if (i % 100 == 0) bar.IncrementExtra();
        }
      });
    for (auto& th : threads) th.join();
    EXPECT_EQ(bar.count(), 80000);
    EXPECT_EQ(bar.extra(), 800);
    bar.Finish();
    bar.Finish();  // Idempotent.
  }
  const std::string text = out.str();
  // One final line, ending the bar, with the full count.
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1);
  const std::string last = text.substr(text.rfind('\r') + 1);
  EXPECT_EQ(last.rfind("work 80000/80000 100.0% ", 0), 0u) << last;
  EXPECT_NE(last.find("ETA 0:00"), std::string::npos) << last;
}

TEST(ProgressBarTest, LogModeWritesPeriodicLines) {
  std::ostringstream captured;
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(captured);
  auto previous = spdlog::default_logger();
  spdlog::set_default_logger(std::make_shared<spdlog::logger>("capture", sink));
  {
    ProgressBarOptions o;
    o.label = "scan";
    o.total = 3;
    o.mode = ProgressBarOptions::Mode::kLog;
    o.log_interval_s = 0.1;
    ProgressBar bar(o);
    bar.Increment();
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    bar.Increment();
  }  // The destructor logs the final state.
  spdlog::set_default_logger(previous);
  const std::string text = captured.str();
  EXPECT_NE(text.find("scan 2/3 66.7%"), std::string::npos) << text;
  EXPECT_EQ(text.find("scan 1/3"), std::string::npos) << text;  // Too early to log.
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 2) << text;
}

TEST(ProgressBarTest, RejectsInvalidOptions) {
  ProgressBarOptions o;
  o.total = -5;
  EXPECT_NE(o.Check(), "");
  EXPECT_THROW(ProgressBar bar(o), UsageError);
  o.total = 5;
  o.log_interval_s = 0;
  EXPECT_THROW(ProgressBar bar(o), UsageError);
}

}  // namespace
}  // namespace dsag::core
