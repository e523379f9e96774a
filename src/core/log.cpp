#include "egowam/core/log.h"

#include <unistd.h>

#include <cstdio>
#include <iomanip>
#include <mutex>
#include <sstream>

namespace egowam {
namespace {
LogLevel g_level = LogLevel::kInfo;
std::mutex g_log_mutex;
}  // namespace

void set_log_level(LogLevel level) { g_level = level; }
LogLevel log_level() { return g_level; }

void log_message(LogLevel level, const std::string& message) {
  static const char* kNames[] = {"debug", "info", "warn", "error"};
  std::lock_guard<std::mutex> lock(g_log_mutex);
  std::fprintf(stderr, "[%s] %s\n", kNames[static_cast<int>(level)], message.c_str());
}

std::string format_duration(double seconds) {
  if (!(seconds >= 0) || seconds > 1e8) return "--";
  std::ostringstream out;
  auto total = static_cast<int64_t>(seconds);
  if (seconds < 60) {
    out << std::fixed << std::setprecision(1) << seconds << "s";
  } else if (seconds < 3600) {
    out << total / 60 << "m" << std::setw(2) << std::setfill('0') << total % 60 << "s";
  } else {
    out << total / 3600 << "h" << std::setw(2) << std::setfill('0') << (total % 3600) / 60 << "m"
        << std::setw(2) << total % 60 << "s";
  }
  return out.str();
}

Progress::Progress(std::string label, int64_t total, std::string unit, double log_every_s)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      log_every_s_(log_every_s),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() {
  if (!finished_) finish();
}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::tick(int64_t n, const std::string& status) {
  done_ += n;
  if (!status.empty()) status_ = status;
  auto now = std::chrono::steady_clock::now();
  double since = std::chrono::duration<double>(now - last_draw_).count();
  if ((tty_ && since >= 0.1) || (!tty_ && since >= log_every_s_)) {
    last_draw_ = now;
    draw(false);
  }
}

void Progress::set_status(const std::string& status) { status_ = status; }

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (log_level() <= LogLevel::kInfo) draw(true);
}

void Progress::draw(bool final_line) {
  if (log_level() > LogLevel::kInfo) return;
  double elapsed = elapsed_s();
  double rate = elapsed > 0 ? done_ / elapsed : 0.0;
  double eta = (rate > 0 && total_ > 0) ? (total_ - done_) / rate : -1;
  std::ostringstream line;
  line << label_ << " ";
  if (total_ > 0) {
    const int width = 24;
    int filled = static_cast<int>(width * std::min<double>(1.0, double(done_) / total_));
    if (tty_) line << "[" << std::string(filled, '#') << std::string(width - filled, '.') << "] ";
    line << done_ << "/" << total_;
  } else {
    line << done_;
  }
  line << " " << std::fixed << std::setprecision(rate < 10 ? 2 : 1) << rate << " " << unit_ << "/s";
  if (final_line) {
    line << " in " << format_duration(elapsed);
  } else if (eta >= 0) {
    line << " eta " << format_duration(eta);
  }
  if (!status_.empty()) line << " | " << status_;
  std::lock_guard<std::mutex> lock(g_log_mutex);
  if (tty_) {
    std::fprintf(stderr, "\r\033[K%s%s", line.str().c_str(), final_line ? "\n" : "");
  } else {
    std::fprintf(stderr, "[info] %s\n", line.str().c_str());
  }
  std::fflush(stderr);
}

std::string format_shape(const std::vector<int64_t>& shape) {
  std::string out = "[";
  for (size_t i = 0; i < shape.size(); ++i) out += (i ? "," : "") + std::to_string(shape[i]);
  return out + "]";
}

}  // namespace egowam
