#pragma once
// Logging to stderr and a progress display for long work: a redrawn bar on a TTY,
// a periodic log line otherwise.
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "egowam/core/error.h"

namespace egowam {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3 };

/// Global verbosity; set once by the binary from --quiet/--verbose.
void set_log_level(LogLevel level);
LogLevel log_level();

void log_message(LogLevel level, const std::string& message);

template <typename... Args>
void log_info(Args&&... args) {
  if (log_level() <= LogLevel::kInfo) log_message(LogLevel::kInfo, detail::concat(std::forward<Args>(args)...));
}
template <typename... Args>
void log_warn(Args&&... args) {
  if (log_level() <= LogLevel::kWarn) log_message(LogLevel::kWarn, detail::concat(std::forward<Args>(args)...));
}
template <typename... Args>
void log_debug(Args&&... args) {
  if (log_level() <= LogLevel::kDebug) log_message(LogLevel::kDebug, detail::concat(std::forward<Args>(args)...));
}

/// Progress of a long loop: step, rate, ETA and a free-form status (losses, counts).
/// On a TTY the line is redrawn at most 10 times a second; otherwise one log line is
/// written every `log_every_s` seconds and at the end.
class Progress {
 public:
  Progress(std::string label, int64_t total, std::string unit = "it", double log_every_s = 10.0);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// Advances by `n` and optionally replaces the status text.
  void tick(int64_t n = 1, const std::string& status = "");
  /// Sets the status text without advancing.
  void set_status(const std::string& status);
  /// Prints the final line; called by the destructor if not called before.
  void finish();

  int64_t done() const { return done_; }
  double elapsed_s() const;

 private:
  void draw(bool final_line);

  std::string label_, unit_, status_;
  int64_t total_, done_ = 0;
  double log_every_s_;
  bool tty_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

/// Seconds formatted as 1h02m03s / 4m05s / 6.7s.
std::string format_duration(double seconds);
/// "[2,3,4]": a tensor or array shape for messages.
std::string format_shape(const std::vector<int64_t>& shape);

}  // namespace egowam
