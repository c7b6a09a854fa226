// Report charts drawn with OpenCV: a bar chart with labels (e.g. per-class
// FID) and a line chart with several series (e.g. training losses).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace dsag::render {

struct ChartOptions {
  int width = 800;
  int height = 480;
  std::string title;
  std::string x_label;
  std::string y_label;
  bool log_y = false;  // Line charts: logarithmic y axis (values must be > 0).
};

struct Series {
  std::string name;
  std::vector<double> x;
  std::vector<double> y;  // Same length as x; non-finite points are skipped.
};

// One bar per value, labelled below (labels are rotated when they are long).
// Throws UsageError if labels and values differ in length.
cv::Mat BarChart(const std::vector<std::string>& labels, const std::vector<double>& values,
                 const ChartOptions& options);

// Several bars per label, one per series, side by side, with a legend
// (e.g. per-class FID of this run and of the baseline).
struct BarSeries {
  std::string name;
  std::vector<double> values;  // One per label; non-finite values draw no bar.
};
cv::Mat GroupedBarChart(const std::vector<std::string>& labels,
                        const std::vector<BarSeries>& series, const ChartOptions& options);

// One polyline per series with a legend. A series with no drawable point
// (every y non-finite, or not positive on a log axis) is named in the legend
// without a colour sample.
cv::Mat LineChart(const std::vector<Series>& series, const ChartOptions& options);

// Tick values for an axis spanning [lo, hi]: "nice" steps of 1, 2 or 5 x 10^k,
// about `target` of them.
std::vector<double> NiceTicks(double lo, double hi, int target = 5);

}  // namespace dsag::render
