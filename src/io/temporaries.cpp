#include "egowam/io/temporaries.h"

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/log.h"

namespace egowam::io {
namespace stdfs = std::filesystem;
namespace {

// Seconds since the epoch at which process `pid` started (/proc), or -1 when unknown.
double process_start_s(long pid) {
  std::ifstream stat_file("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat_file, line)) return -1;
  // Field 2 (the command) is in parentheses and may hold spaces: fields 3.. follow the last ')'.
  const size_t close = line.rfind(')');
  if (close == std::string::npos) return -1;
  std::istringstream fields(line.substr(close + 1));
  std::string field;
  for (int i = 3; i <= 22 && fields >> field; ++i)
    if (i == 22) {
      std::ifstream boot("/proc/stat");
      std::string key;
      double btime = -1;
      while (boot >> key)
        if (key == "btime") boot >> btime;
      if (btime < 0) return -1;
      return btime + std::stod(field) / static_cast<double>(sysconf(_SC_CLK_TCK));
    }
  return -1;
}

// True when the process `pid` may still be writing a temporary last modified at `mtime_s`.
bool writer_alive(long pid, double mtime_s) {
  if (pid <= 0) return false;
  if (kill(static_cast<pid_t>(pid), 0) != 0 && errno != EPERM) return false;
  // A process that started after the temporary's last change did not write it (pid reuse).
  // /proc's boot time has a resolution of one second: a margin of two.
  const double start_s = process_start_s(pid);
  return start_s < 0 || start_s <= mtime_s + 2.0;
}

}  // namespace

bool is_stale_temporary(const std::string& path) {
  static const std::regex tmp_pattern(R"(\.tmp-([0-9]+)-[0-9]+)");
  const std::string name = stdfs::path(path).filename().string();
  struct stat info {};
  if (lstat(path.c_str(), &info) != 0) return false;
  const double mtime_s = static_cast<double>(info.st_mtim.tv_sec) + info.st_mtim.tv_nsec * 1e-9;
  // Nested temporaries (a temporary of a temporary) carry several writers: stale when any is gone.
  for (auto it = std::sregex_iterator(name.begin(), name.end(), tmp_pattern); it != std::sregex_iterator(); ++it) {
    long pid = 0;
    try {
      pid = std::stol((*it)[1].str());
    } catch (const std::exception&) {
      return true;  // not a pid any process can have
    }
    if (!writer_alive(pid, mtime_s)) return true;
  }
  return false;
}

std::vector<std::string> remove_stale_temporaries(const std::string& dir, const std::string& prefix) {
  std::vector<std::string> removed;
  std::error_code ec;
  if (!stdfs::is_directory(dir, ec)) return removed;
  std::vector<std::string> candidates;
  for (const auto& item : stdfs::directory_iterator(dir, ec)) {
    const std::string name = item.path().filename().string();
    if (name.rfind(prefix, 0) != 0 || name.find(".tmp-") == std::string::npos) continue;
    candidates.push_back(item.path().string());
  }
  if (ec) fail(dir, ": cannot list folder: ", ec.message());
  for (const std::string& path : candidates) {
    if (!is_stale_temporary(path)) continue;
    stdfs::remove_all(path, ec);
    if (ec) fail(path, ": cannot remove stale temporary: ", ec.message());
    log_info("removed stale temporary ", path, " (its writer is gone)");
    removed.push_back(path);
  }
  return removed;
}

std::vector<std::string> remove_stale_siblings(const std::string& path) {
  stdfs::path p(path);
  while (!p.empty() && p.filename().empty()) p = p.parent_path();  // "dir/" -> "dir"
  const std::string parent = p.parent_path().empty() ? "." : p.parent_path().string();
  return remove_stale_temporaries(parent, p.filename().string() + ".tmp-");
}

}  // namespace egowam::io
