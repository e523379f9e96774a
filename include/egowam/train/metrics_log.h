#pragma once
// Training metrics: one CSV (metrics.csv, a row per logged step, flushed per row so a
// crash loses nothing already logged) and TensorBoard event files
// (events.out.tfevents.<time>.egowam), written with our own TFRecord + protobuf encoder.
#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace egowam::train {

/// Appends scalar metrics to `<dir>/metrics.csv` and a TensorBoard event file.
/// The CSV columns are `step` plus `columns`; a resumed run (append = true) keeps the
/// existing file and drops rows with step >= `first_step` so no step appears twice.
class MetricsLog {
 public:
  MetricsLog(const std::string& dir, std::vector<std::string> columns, bool append = false,
             int64_t first_step = 0);
  /// Logs the given values at `step` (missing columns are left empty in the CSV).
  void log(int64_t step, const std::map<std::string, double>& values);
  const std::string& csv_path() const { return csv_path_; }
  const std::string& events_path() const { return events_path_; }

 private:
  void write_event(const std::string& event_bytes);

  std::vector<std::string> columns_;
  std::string csv_path_, events_path_;
  std::ofstream csv_, events_;
};

/// Reads a metrics CSV back: column name -> values (NaN where empty), plus "step".
std::map<std::string, std::vector<double>> read_metrics_csv(const std::string& path);

}  // namespace egowam::train
