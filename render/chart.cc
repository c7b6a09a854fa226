#include "render/chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace dsag::render {
namespace {

const cv::Scalar kBg(255, 255, 255), kAxis(60, 60, 60), kGrid(225, 225, 225), kBar(180, 119, 31);
// Tableau-like palette (BGR) for series.
const cv::Scalar kPalette[] = {{180, 119, 31},  {14, 127, 255}, {44, 160, 44},   {40, 39, 214},
                               {189, 103, 148}, {75, 86, 140},  {194, 119, 227}, {127, 127, 127},
                               {34, 189, 188},  {207, 190, 23}};
constexpr size_t kColours = sizeof(kPalette) / sizeof(kPalette[0]);

std::string FormatTick(double v) {
  char buf[32];
  if (v != 0 && (std::abs(v) >= 1e5 || std::abs(v) < 1e-3))
    std::snprintf(buf, sizeof(buf), "%.0e", v);
  else
    std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

struct Frame {
  cv::Rect plot;
  double x0, x1, y0, y1;
  bool log_y;
  double Y(double v) const {
    const double a = log_y ? std::log10(v) : v;
    return plot.y + plot.height - (a - y0) / (y1 - y0) * plot.height;
  }
  double X(double v) const { return plot.x + (v - x0) / (x1 - x0) * plot.width; }
};

void PutText(cv::Mat* img, const std::string& s, cv::Point at, double scale = 0.45,
             cv::Scalar color = kAxis) {
  cv::putText(*img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, color, 1, cv::LINE_AA);
}

int TextWidth(const std::string& s, double scale = 0.45) {
  int base = 0;
  return cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base).width;
}

void DrawAxes(cv::Mat* img, const Frame& f, const ChartOptions& o) {
  const auto ticks = f.log_y ? NiceTicks(f.y0, f.y1, 5) : NiceTicks(f.y0, f.y1, 6);
  for (double t : ticks) {
    const double v = f.log_y ? std::pow(10.0, t) : t;
    const int y = static_cast<int>(std::lround(f.Y(v)));
    if (y < f.plot.y - 1 || y > f.plot.y + f.plot.height + 1) continue;
    cv::line(*img, {f.plot.x, y}, {f.plot.x + f.plot.width, y}, kGrid, 1);
    const std::string s = FormatTick(v);
    PutText(img, s, {f.plot.x - TextWidth(s) - 6, y + 4});
  }
  cv::rectangle(*img, f.plot, kAxis, 1);
  if (!o.title.empty()) PutText(img, o.title, {(o.width - TextWidth(o.title, 0.6)) / 2, 24}, 0.6);
  if (!o.y_label.empty()) PutText(img, o.y_label, {8, f.plot.y - 10});
  if (!o.x_label.empty())
    PutText(img, o.x_label, {f.plot.x + (f.plot.width - TextWidth(o.x_label)) / 2, o.height - 8});
}

// The legend's box in the plot's top-right corner, wide enough for the
// colour sample (`sample` px before each name) and the longest name: what is
// drawn under it is faded to 15 %, so the lines that run beneath do not
// cross the names. Returns the left edge of the entries.
int LegendBox(cv::Mat* img, const Frame& f, const std::vector<std::string>& names, int sample) {
  int widest = 0;
  for (const auto& n : names) widest = std::max(widest, TextWidth(n));
  const int width = std::min(f.plot.width, widest + sample + 10);
  const int lx = f.plot.x + f.plot.width - width + 4;
  const cv::Rect box = cv::Rect(lx - 6, f.plot.y + 3, width, 18 * static_cast<int>(names.size()) + 6) &
                       cv::Rect(0, 0, img->cols, img->rows);
  if (box.area() > 0) {
    cv::Mat under = (*img)(box);
    cv::addWeighted(under, 0.15, cv::Mat(under.size(), under.type(), kBg), 0.85, 0, under);
  }
  return lx;
}

}  // namespace

std::vector<double> NiceTicks(double lo, double hi, int target) {
  if (!(hi > lo)) hi = lo + 1;
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  // Integer multiples of the step, divided by a power of ten where the step is
  // fractional, so that e.g. 0.3 is the double closest to 0.3.
  const double m = std::round(step / mag);
  const double inv = mag < 1 ? std::round(1 / mag) : 0;
  std::vector<double> ticks;
  for (long i = static_cast<long>(std::ceil(lo / step - 1e-9));
       i <= static_cast<long>(std::floor(hi / step + 1e-9)); ++i)
    ticks.push_back(inv > 0 ? (i * m) / inv : i * m * mag);
  return ticks;
}

cv::Mat BarChart(const std::vector<std::string>& labels, const std::vector<double>& values,
                 const ChartOptions& o) {
  return GroupedBarChart(labels, {BarSeries{"", values}}, o);
}

cv::Mat GroupedBarChart(const std::vector<std::string>& labels,
                        const std::vector<BarSeries>& series, const ChartOptions& o) {
  if (series.empty()) throw core::UsageError("GroupedBarChart: no series");
  for (const BarSeries& s : series)
    if (labels.size() != s.values.size())
      throw core::UsageError("BarChart: " + std::to_string(labels.size()) + " labels for " +
                             std::to_string(s.values.size()) + " values");
  cv::Mat img(o.height, o.width, CV_8UC3, kBg);
  size_t longest = 0;
  for (const auto& l : labels) longest = std::max(longest, l.size());
  const bool rotate = labels.size() > 12 || longest * labels.size() * 7 > size_t(o.width) * 0.8;
  const int bottom = rotate ? std::min(o.height / 3, 12 + 6 * static_cast<int>(longest)) : 40;
  Frame f{cv::Rect(70, 40, o.width - 90, o.height - 40 - bottom - 10),
          -0.5,
          std::max<double>(0.5, labels.size() - 0.5),
          0,
          1,
          false};
  double lo = 0, hi = 0;
  for (const BarSeries& s : series)
    for (double v : s.values)
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  if (hi == lo) hi = lo + 1;
  const auto ticks = NiceTicks(lo, hi, 6);
  f.y0 = std::min(lo, ticks.front());
  f.y1 = std::max(hi, ticks.back());
  DrawAxes(&img, f, o);
  const double w = f.plot.width / std::max<double>(1, labels.size());
  const double bw = 0.7 * w / static_cast<double>(series.size());
  for (size_t i = 0; i < labels.size(); ++i) {
    const double x = f.X(static_cast<double>(i));
    for (size_t k = 0; k < series.size(); ++k) {
      const double v = series[k].values[i];
      if (!std::isfinite(v) || v == 0) continue;
      const int top = static_cast<int>(std::lround(f.Y(std::max(v, 0.0))));
      const int base = static_cast<int>(std::lround(f.Y(std::min(v, 0.0))));
      const double left = x - 0.35 * w + bw * static_cast<double>(k);
      cv::rectangle(img, cv::Point(static_cast<int>(left), top),
                    cv::Point(static_cast<int>(left + bw) - (series.size() > 1 ? 1 : 0), base),
                    series.size() == 1 ? kBar : kPalette[k % kColours], -1);
    }
    const int y0 = f.plot.y + f.plot.height + 14;
    if (!rotate) {
      PutText(&img, labels[i], {static_cast<int>(x) - TextWidth(labels[i], 0.4) / 2, y0}, 0.4);
    } else {
      // Draw the label on its own canvas and rotate it 90 degrees.
      const int tw = TextWidth(labels[i], 0.35) + 4;
      cv::Mat text(14, tw, CV_8UC3, kBg);
      PutText(&text, labels[i], {2, 10}, 0.35);
      cv::Mat rotated;
      cv::rotate(text, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
      const int h = std::min(rotated.rows, o.height - y0 + 10);
      const int left = static_cast<int>(x) - 7;
      if (left >= 0 && left + rotated.cols <= o.width && h > 0)
        rotated(cv::Rect(0, rotated.rows - h, rotated.cols, h))
            .copyTo(img(cv::Rect(left, y0 - 10, rotated.cols, h)));
    }
  }
  if (series.size() > 1) {
    std::vector<std::string> names;
    for (const auto& s : series) names.push_back(s.name);
    const int lx = LegendBox(&img, f, names, 20);
    for (size_t k = 0; k < series.size(); ++k) {
      const int ly = f.plot.y + 16 + 18 * static_cast<int>(k);
      cv::rectangle(img, {lx, ly - 9}, {lx + 14, ly + 1}, kPalette[k % kColours], -1);
      PutText(&img, series[k].name, {lx + 20, ly});
    }
  }
  return img;
}

cv::Mat LineChart(const std::vector<Series>& series, const ChartOptions& o) {
  cv::Mat img(o.height, o.width, CV_8UC3, kBg);
  double x0 = std::numeric_limits<double>::max(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& s : series) {
    if (s.x.size() != s.y.size())
      throw core::UsageError("LineChart: series '" + s.name + "' has x and y of different length");
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (o.log_y && s.y[i] <= 0)) continue;
      const double y = o.log_y ? std::log10(s.y[i]) : s.y[i];
      x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  }
  if (x0 > x1) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 == x0) x1 = x0 + 1;
  if (y1 == y0) y1 = y0 + 1;
  const double pad = 0.05 * (y1 - y0);
  Frame f{cv::Rect(70, 40, o.width - 90, o.height - 90), x0, x1, y0 - pad, y1 + pad, o.log_y};
  DrawAxes(&img, f, o);
  for (double t : NiceTicks(x0, x1, 6)) {
    const int x = static_cast<int>(std::lround(f.X(t)));
    const std::string s = FormatTick(t);
    PutText(&img, s, {x - TextWidth(s) / 2, f.plot.y + f.plot.height + 16});
  }
  std::vector<bool> drawn(series.size(), false);
  std::vector<std::string> names;
  for (size_t k = 0; k < series.size(); ++k) {
    const cv::Scalar c = kPalette[k % kColours];
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < series[k].x.size(); ++i) {
      const double y = series[k].y[i];
      if (!std::isfinite(series[k].x[i]) || !std::isfinite(y) || (o.log_y && y <= 0)) continue;
      pts.emplace_back(static_cast<int>(std::lround(f.X(series[k].x[i]))),
                       static_cast<int>(std::lround(f.Y(y))));
    }
    if (pts.size() > 1) cv::polylines(img, pts, false, c, 2, cv::LINE_AA);
    if (pts.size() == 1) cv::circle(img, pts[0], 3, c, -1, cv::LINE_AA);
    drawn[k] = !pts.empty();
    names.push_back(series[k].name);
  }
  // The legend over every line.
  const int lx = LegendBox(&img, f, names, 26);
  for (size_t k = 0; k < series.size(); ++k) {
    const int ly = f.plot.y + 16 + 18 * static_cast<int>(k);
    // A series with nothing drawn keeps its legend row, without a colour
    // sample that would point at a line that is not there.
    if (drawn[k]) cv::line(img, {lx, ly - 4}, {lx + 20, ly - 4}, kPalette[k % kColours], 2, cv::LINE_AA);
    PutText(&img, series[k].name, {lx + 26, ly});
  }
  return img;
}

}  // namespace dsag::render
