#include "egowam/run/run_dir.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <vector>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/temporaries.h"

namespace egowam::run {
namespace {

constexpr const char* kStepPrefix = "step_";

// The name `latest` holds, without its newline; "" when absent.
std::string latest_name(const std::string& run_dir) {
  const std::string latest = fs::join(checkpoints_dir(run_dir), "latest");
  if (!fs::exists(latest)) return "";
  std::string name = fs::read_text(latest);
  while (!name.empty() && (name.back() == '\n' || name.back() == ' ')) name.pop_back();
  return name;
}

}  // namespace

RunLock::RunLock(const std::string& run_dir) {
  fs::ensure_dir(run_dir);
  const std::string path = fs::join(run_dir, ".lock");
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) fail(path, ": cannot open the run lock: ", std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK)
      fail(run_dir, ": another egowam process is writing this run (", path, " is locked); wait for it or use another --out");
    fail(path, ": cannot lock the run: ", std::strerror(err));
  }
}

RunLock::~RunLock() {
  if (fd_ >= 0) ::close(fd_);  // closing releases the flock
}

int clean_run_temporaries(const std::string& run_dir) {
  return static_cast<int>(io::remove_stale_temporaries(run_dir).size() +
                          io::remove_stale_temporaries(checkpoints_dir(run_dir)).size());
}

std::string step_name(int64_t step) {
  std::ostringstream out;
  out << kStepPrefix << std::setw(7) << std::setfill('0') << step;
  return out.str();
}

std::string checkpoints_dir(const std::string& run_dir) { return fs::join(run_dir, "checkpoints"); }

std::string latest_checkpoint(const std::string& run_dir) {
  const std::string latest = fs::join(checkpoints_dir(run_dir), "latest");
  check(fs::exists(latest), run_dir, ": no checkpoint to resume from (", latest, " missing)");
  const std::string name = latest_name(run_dir);
  const std::string dir = fs::join(checkpoints_dir(run_dir), name);
  check(!name.empty() && fs::is_directory(dir), latest, ": names '", name, "', which is not a checkpoint folder");
  return dir;
}

std::string resolve_checkpoint(const std::string& path) {
  namespace stdfs = std::filesystem;
  if (path.empty()) return path;
  // A run folder has a config.yaml too: look for its checkpoints first.
  if (fs::exists(fs::join(checkpoints_dir(path), "latest"))) return latest_checkpoint(path);
  if (fs::exists(fs::join(path, "config.yaml"))) return path;
  stdfs::path p = stdfs::path(path).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();  // a trailing separator
  if (p.filename() == "checkpoints" && fs::exists((p / "latest").string())) return latest_checkpoint(p.parent_path().string());
  if (p.filename() == "latest" && stdfs::is_regular_file(p) && p.parent_path().filename() == "checkpoints")
    return latest_checkpoint(p.parent_path().parent_path().string());
  return path;
}

int64_t latest_step(const std::string& run_dir) {
  const std::string name = latest_name(run_dir);
  if (name.rfind(kStepPrefix, 0) != 0 || !fs::is_directory(fs::join(checkpoints_dir(run_dir), name))) return -1;
  try {
    return std::stoll(name.substr(std::char_traits<char>::length(kStepPrefix)));
  } catch (const std::exception&) {
    return -1;
  }
}

void mark_latest(const std::string& run_dir, int64_t step) {
  fs::write_text_atomic(fs::join(checkpoints_dir(run_dir), "latest"), step_name(step) + "\n");
}

void prune_checkpoints(const std::string& run_dir, int64_t keep) {
  check(keep >= 1, run_dir, ": keeping ", keep, " checkpoints would delete the newest (keep at least 1)");
  const std::string dir = checkpoints_dir(run_dir);
  const std::string newest = latest_name(run_dir);
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_directory() && name.rfind(kStepPrefix, 0) == 0 && name.find(".tmp-") == std::string::npos)
      names.push_back(name);
  }
  std::sort(names.begin(), names.end());  // zero-padded: name order is step order
  for (size_t i = 0; i + static_cast<size_t>(keep) < names.size(); ++i)
    if (names[i] != newest) std::filesystem::remove_all(fs::join(dir, names[i]));
}

}  // namespace egowam::run
