#include "egowam/train/metrics_log.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"

namespace egowam::train {
namespace {

// Minimal protobuf wire encoding for tensorflow.Event / Summary.
void put_varint(std::string& out, uint64_t v) {
  while (v >= 0x80) {
    out.push_back(char((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out.push_back(char(v));
}
void put_tag(std::string& out, int field, int wire_type) { put_varint(out, uint64_t(field) << 3 | wire_type); }
void put_bytes(std::string& out, int field, const std::string& bytes) {
  put_tag(out, field, 2);
  put_varint(out, bytes.size());
  out += bytes;
}
void put_double(std::string& out, int field, double v) {
  put_tag(out, field, 1);
  char raw[8];
  std::memcpy(raw, &v, 8);
  out.append(raw, 8);
}
void put_float(std::string& out, int field, float v) {
  put_tag(out, field, 5);
  char raw[4];
  std::memcpy(raw, &v, 4);
  out.append(raw, 4);
}

double wall_time() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Event { double wall_time = 1; int64 step = 2; string file_version = 3; Summary summary = 5; }
std::string event_header() {
  std::string event;
  put_double(event, 1, wall_time());
  put_bytes(event, 3, "brain.Event:2");
  return event;
}

// Summary { repeated Value value = 1; }  Value { string tag = 1; float simple_value = 2; }
std::string scalar_event(int64_t step, const std::map<std::string, double>& values) {
  std::string summary;
  for (const auto& [tag, v] : values) {
    std::string value;
    put_bytes(value, 1, tag);
    put_float(value, 2, float(v));
    put_bytes(summary, 1, value);
  }
  std::string event;
  put_double(event, 1, wall_time());
  put_tag(event, 2, 0);
  put_varint(event, uint64_t(step));
  put_bytes(event, 5, summary);
  return event;
}

uint32_t masked_crc(const void* data, size_t size) {
  uint32_t crc = fs::crc32c(data, size);
  return ((crc >> 15) | (crc << 17)) + 0xa282ead8u;
}

std::string join_row(const std::vector<std::string>& cells) {
  std::string row;
  for (size_t i = 0; i < cells.size(); ++i) row += (i ? "," : "") + cells[i];
  return row + "\n";
}

std::vector<std::string> split_row(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  std::string cell;
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

}  // namespace

namespace {
// A cell as a number; throws naming the file, line and column on anything else.
double parse_cell(const std::string& text, const std::string& path, int line, const std::string& column) {
  size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size())
    fail(path, ": line ", line, ", column '", column, "' = '", text, "' is not a number (a corrupt metrics file?)");
  return value;
}
}  // namespace

MetricsLog::MetricsLog(const std::string& dir, std::vector<std::string> columns, bool append, int64_t first_step)
    : columns_(std::move(columns)), csv_path_(fs::join(dir, "metrics.csv")) {
  fs::ensure_dir(dir);
  std::vector<std::string> header{"step"};
  header.insert(header.end(), columns_.begin(), columns_.end());
  if (append && fs::exists(csv_path_)) {
    // Keep rows before first_step: the run resumes from there.
    std::stringstream old(fs::read_text(csv_path_));
    std::string line, kept;
    std::getline(old, line);
    // A run resumed by a version that logs other columns: the kept rows move to the new header
    // by column name (cells of new columns empty; dropped columns named in a warning).
    const std::vector<std::string> old_header = split_row(line);
    const bool same = line + "\n" == join_row(header);
    std::vector<int> source;  // new column -> old column index, -1: none
    if (!same) {
      check(!old_header.empty() && old_header[0] == "step", csv_path_, ": first column is '",
            old_header.empty() ? "" : old_header[0], "', not 'step' (not a metrics file?)");
      std::string dropped;
      for (const auto& name : old_header)
        if (std::find(header.begin(), header.end(), name) == header.end()) dropped += (dropped.empty() ? "" : ", ") + name;
      for (const auto& name : header) {
        auto it = std::find(old_header.begin(), old_header.end(), name);
        source.push_back(it == old_header.end() ? -1 : static_cast<int>(it - old_header.begin()));
      }
      log_warn(csv_path_, ": this run logs other columns than the file has; rows kept under the new header",
               dropped.empty() ? "" : " (dropped: " + dropped + ")");
    }
    kept = join_row(header);
    int number = 1;
    while (std::getline(old, line)) {
      ++number;
      if (line.empty()) continue;
      const auto cells = split_row(line);
      if (parse_cell(cells[0], csv_path_, number, "step") >= static_cast<double>(first_step)) continue;
      if (same) {
        kept += line + "\n";
        continue;
      }
      std::vector<std::string> row;
      for (int i : source) row.push_back(i >= 0 && i < static_cast<int>(cells.size()) ? cells[static_cast<size_t>(i)] : "");
      kept += join_row(row);
    }
    fs::write_text_atomic(csv_path_, kept);
    csv_.open(csv_path_, std::ios::app);
  } else {
    csv_.open(csv_path_, std::ios::trunc);
    csv_ << join_row(header);
  }
  if (!csv_) fail(csv_path_, ": cannot open for writing");
  csv_.flush();
  auto seconds = static_cast<int64_t>(wall_time());
  events_path_ = fs::join(dir, "events.out.tfevents." + std::to_string(seconds) + ".egowam");
  events_.open(events_path_, std::ios::binary | std::ios::trunc);
  if (!events_) fail(events_path_, ": cannot open for writing");
  write_event(event_header());
}

void MetricsLog::write_event(const std::string& event_bytes) {
  uint64_t length = event_bytes.size();
  uint32_t length_crc = masked_crc(&length, 8);
  uint32_t data_crc = masked_crc(event_bytes.data(), event_bytes.size());
  events_.write(reinterpret_cast<const char*>(&length), 8);
  events_.write(reinterpret_cast<const char*>(&length_crc), 4);
  events_.write(event_bytes.data(), std::streamsize(event_bytes.size()));
  events_.write(reinterpret_cast<const char*>(&data_crc), 4);
  events_.flush();
  if (!events_) fail(events_path_, ": write failed (disk full?)");
}

void MetricsLog::log(int64_t step, const std::map<std::string, double>& values) {
  std::vector<std::string> cells{std::to_string(step)};
  for (const auto& column : columns_) {
    auto it = values.find(column);
    if (it == values.end() || !std::isfinite(it->second)) {
      cells.push_back(it == values.end() ? "" : (std::isnan(it->second) ? "nan" : "inf"));
    } else {
      std::ostringstream v;
      v.precision(7);
      v << it->second;
      cells.push_back(v.str());
    }
  }
  csv_ << join_row(cells);
  csv_.flush();
  if (!csv_) fail(csv_path_, ": write failed (disk full?)");
  write_event(scalar_event(step, values));
}

std::map<std::string, std::vector<double>> read_metrics_csv(const std::string& path) {
  std::stringstream in(fs::read_text(path));
  std::string line;
  if (!std::getline(in, line)) fail(path, ": empty metrics file");
  std::vector<std::string> header = split_row(line);
  std::map<std::string, std::vector<double>> out;
  int row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (line.empty()) continue;
    auto cells = split_row(line);
    if (cells.size() != header.size()) fail(path, ": row ", row, " has ", cells.size(), " cells, header has ", header.size());
    for (size_t i = 0; i < header.size(); ++i) {
      out[header[i]].push_back(cells[i].empty() ? std::numeric_limits<double>::quiet_NaN()
                                                 : parse_cell(cells[i], path, row, header[i]));
    }
  }
  return out;
}

}  // namespace egowam::train
