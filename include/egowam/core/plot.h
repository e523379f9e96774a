#pragma once
// Figures through gnuplot (gnuplot-nox, pngcairo terminal): line plots for loss curves,
// grouped bars with error bars for study results, labelled scatter plots for embeddings.
// Each call writes its PNG atomically and throws egowam::Error if gnuplot fails.
#include <limits>
#include <string>
#include <vector>

namespace egowam {

struct LineSeries {
  std::string name;
  std::vector<double> x, y;  // NaN values are skipped
};

struct LinePlot {
  std::string title, xlabel, ylabel;
  bool log_y = false;
  int width = 900, height = 500;
  /// NaN y values end a segment (else they are skipped and the line joins across them).
  bool break_at_nan = false;
  int line_width = 2;
  /// Both finite: a fixed y range; else gnuplot's.
  double ymin = std::numeric_limits<double>::quiet_NaN(), ymax = std::numeric_limits<double>::quiet_NaN();
};

void plot_lines(const std::string& png_path, const LinePlot& plot, const std::vector<LineSeries>& series);

/// One bar group member: a value per category with an error interval [lower, upper].
struct BarSeries {
  std::string name;
  std::vector<double> value, lower, upper;
};

struct BarPlot {
  std::string title, ylabel;
  std::vector<std::string> categories;  // x-axis groups (e.g. splits)
  double ymin = 0, ymax = 1;
  int width = 1000, height = 500;
};

void plot_bars(const std::string& png_path, const BarPlot& plot, const std::vector<BarSeries>& series);

struct ScatterSeries {
  std::string name;
  std::vector<double> x, y;
};

/// Bars on rows over time (a schedule): bar i of a series spans [start[i], end[i]] on row[i]
/// (rows 1..rows, bottom up), a filled box with a white edge, so bars that touch show apart.
struct TimelineSeries {
  std::string name;
  std::vector<double> start, end;
  std::vector<int> row;
};

struct TimelinePlot {
  std::string title, xlabel, ylabel;
  int rows = 1;
  int width = 900, height = 300;
};

void plot_timeline(const std::string& png_path, const TimelinePlot& plot, const std::vector<TimelineSeries>& series);

void plot_scatter(const std::string& png_path, const std::string& title, const std::vector<ScatterSeries>& series,
                  int width = 700, int height = 600);

}  // namespace egowam
