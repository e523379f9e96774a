#include "egowam/core/plot.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"

namespace egowam {
namespace {

// A gnuplot string literal; `label` escapes '_' so enhanced text prints it literally
// (file names must not be escaped that way).
std::string quote(const std::string& text, bool label = true) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out.push_back('\\');
    if (label && c == '_') {
      out += "\\\\_";  // gnuplot enhanced text: a literal underscore
      continue;
    }
    out.push_back(c);
  }
  return out + "\"";
}

// Runs a gnuplot script whose `set output` points at a temporary PNG, then commits it.
void run_gnuplot(const std::string& png_path, const std::string& body, const std::vector<std::string>& data_blocks,
                 int width, int height) {
  fs::AtomicPath out(png_path);
  std::ostringstream script;
  script << "set terminal pngcairo size " << width << "," << height << " font 'sans,10' enhanced\n";
  script << "set output " << quote(out.tmp(), /*label=*/false) << "\n";
  for (size_t i = 0; i < data_blocks.size(); ++i) script << "$d" << i << " << EOD\n" << data_blocks[i] << "EOD\n";
  script << body << "\n";
  std::string script_path = out.tmp() + ".gp";
  {
    std::ofstream file(script_path);
    file << script.str();
  }
  std::string command = "gnuplot " + script_path + " 2>" + script_path + ".err";
  int status = std::system(command.c_str());
  std::string errors = fs::exists(script_path + ".err") ? fs::read_text(script_path + ".err") : "";
  std::filesystem::remove(script_path);
  std::filesystem::remove(script_path + ".err");
  if (status != 0 || !fs::exists(out.tmp()) || std::filesystem::file_size(out.tmp()) == 0) {
    // gnuplot's message is its last non-blank line (the lines before echo the script).
    std::string message;
    std::stringstream lines(errors);
    for (std::string line; std::getline(lines, line);) {
      if (line.find_first_not_of(" \t^") != std::string::npos) message = line;
    }
    fail(png_path, ": gnuplot failed (exit ", status, "): ", message);
  }
  out.commit();
}

std::string number(double v) {
  if (!std::isfinite(v)) return "NaN";
  std::ostringstream out;
  out.precision(9);
  out << v;
  return out.str();
}

}  // namespace

void plot_lines(const std::string& png_path, const LinePlot& plot, const std::vector<LineSeries>& series) {
  check(!series.empty(), png_path, ": a line plot needs at least one series");
  std::vector<std::string> blocks;
  std::ostringstream body;
  body << "set title " << quote(plot.title) << "\nset xlabel " << quote(plot.xlabel) << "\nset ylabel "
       << quote(plot.ylabel) << "\nset grid\nset key outside right\n";
  if (plot.log_y) body << "set logscale y\n";
  if (std::isfinite(plot.ymin) && std::isfinite(plot.ymax))
    body << "set yrange [" << number(plot.ymin) << ":" << number(plot.ymax) << "]\n";
  body << "plot ";
  for (size_t i = 0; i < series.size(); ++i) {
    const auto& s = series[i];
    check(s.x.size() == s.y.size(), png_path, ": series '", s.name, "' has ", s.x.size(), " x and ", s.y.size(), " y");
    std::ostringstream data;
    for (size_t j = 0; j < s.x.size(); ++j) {
      if (std::isfinite(s.y[j]) && (!plot.log_y || s.y[j] > 0)) data << number(s.x[j]) << " " << number(s.y[j]) << "\n";
      else if (plot.break_at_nan && std::isnan(s.y[j])) data << "\n";  // a blank line ends a segment
    }
    blocks.push_back(data.str().empty() ? "NaN NaN\n" : data.str());
    body << (i ? ", " : "") << "$d" << i << " using 1:2 with lines lw " << plot.line_width << " title " << quote(s.name);
  }
  run_gnuplot(png_path, body.str(), blocks, plot.width, plot.height);
}

void plot_bars(const std::string& png_path, const BarPlot& plot, const std::vector<BarSeries>& series) {
  check(!series.empty() && !plot.categories.empty(), png_path, ": a bar plot needs series and categories");
  // One row per category: value, lower, upper for each series (gnuplot histogram errorbars).
  std::ostringstream data;
  for (size_t c = 0; c < plot.categories.size(); ++c) {
    data << quote(plot.categories[c]);
    for (const auto& s : series) {
      check(s.value.size() == plot.categories.size() && s.lower.size() == s.value.size() &&
                s.upper.size() == s.value.size(),
            png_path, ": series '", s.name, "' needs value/lower/upper per category");
      data << " " << number(s.value[c]) << " " << number(s.lower[c]) << " " << number(s.upper[c]);
    }
    data << "\n";
  }
  std::ostringstream body;
  body << "set title " << quote(plot.title) << "\nset ylabel " << quote(plot.ylabel) << "\nset yrange ["
       << plot.ymin << ":" << plot.ymax << "]\n"
       << "set style data histogram\nset style histogram errorbars gap 2 lw 1\n"
       << "set style fill solid 0.8 border -1\nset boxwidth 0.9\nset grid ytics\nset key outside right\n"
       << "set bars 0.5\nplot ";
  for (size_t i = 0; i < series.size(); ++i) {
    int col = 2 + 3 * int(i);
    body << (i ? ", " : "") << "$d0 using " << col << ":" << col + 1 << ":" << col + 2
         << (i ? "" : ":xtic(1)") << " title " << quote(series[i].name);
  }
  run_gnuplot(png_path, body.str(), {data.str()}, plot.width, plot.height);
}

void plot_timeline(const std::string& png_path, const TimelinePlot& plot, const std::vector<TimelineSeries>& series) {
  check(!series.empty(), png_path, ": a timeline needs at least one series");
  check(plot.rows >= 1, png_path, ": a timeline needs at least one row (rows = ", plot.rows, ")");
  std::vector<std::string> blocks;
  std::ostringstream body;
  body << "set title " << quote(plot.title) << "\nset xlabel " << quote(plot.xlabel) << "\nset ylabel "
       << quote(plot.ylabel) << "\nset grid\nset key outside right\nset yrange [0.5:" << plot.rows << ".5]\n"
       << "set ytics 1\nset style fill solid 1.0 border lc rgb 'white'\nplot ";
  for (size_t i = 0; i < series.size(); ++i) {
    const auto& s = series[i];
    check(s.start.size() == s.end.size() && s.row.size() == s.start.size(), png_path, ": series '", s.name,
          "' needs a start, an end and a row per bar");
    std::ostringstream data;  // x y xlow xhigh ylow yhigh: a box per bar, 0.6 of a row high
    for (size_t j = 0; j < s.start.size(); ++j)
      data << number(0.5 * (s.start[j] + s.end[j])) << " " << s.row[j] << " " << number(s.start[j]) << " "
           << number(s.end[j]) << " " << s.row[j] - 0.3 << " " << s.row[j] + 0.3 << "\n";
    blocks.push_back(data.str().empty() ? "NaN NaN NaN NaN NaN NaN\n" : data.str());
    body << (i ? ", " : "") << "$d" << i << " using 1:2:3:4:5:6 with boxxyerror title " << quote(s.name);
  }
  run_gnuplot(png_path, body.str(), blocks, plot.width, plot.height);
}

void plot_scatter(const std::string& png_path, const std::string& title, const std::vector<ScatterSeries>& series,
                  int width, int height) {
  check(!series.empty(), png_path, ": a scatter plot needs at least one series");
  std::vector<std::string> blocks;
  std::ostringstream body;
  body << "set title " << quote(title) << "\nset grid\nset key outside right\nplot ";
  for (size_t i = 0; i < series.size(); ++i) {
    const auto& s = series[i];
    check(s.x.size() == s.y.size(), png_path, ": series '", s.name, "' has mismatched x and y");
    std::ostringstream data;
    for (size_t j = 0; j < s.x.size(); ++j) data << number(s.x[j]) << " " << number(s.y[j]) << "\n";
    blocks.push_back(data.str().empty() ? "NaN NaN\n" : data.str());
    body << (i ? ", " : "") << "$d" << i << " using 1:2 with points pt 7 ps 0.6 title " << quote(s.name);
  }
  run_gnuplot(png_path, body.str(), blocks, width, height);
}

}  // namespace egowam
