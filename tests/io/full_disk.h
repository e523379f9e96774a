#pragma once
// A full disk for tests: runs a write in a child process whose `dir` is a fresh tmpfs of a
// few hundred kilobytes, mounted in the child's own mount namespace (as root, or as a user
// through a user namespace: `unshare -rm`), so nothing outside the test sees it. The child
// reports the egowam::Error the write threw and every file left on the tmpfs.
#include <fcntl.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "egowam/core/error.h"

namespace egowam::testing {

struct FullDiskResult {
  /// Empty when the child ran; else why no tmpfs could be mounted (the test skips).
  std::string skip_reason;
  /// The egowam::Error message of the write ("" when it did not throw); a crash or another
  /// exception type is reported here too, prefixed "NOT AN EGOWAM ERROR: ".
  std::string error;
  /// Paths (relative to the tmpfs) of every file and folder left after the write.
  std::vector<std::string> leftovers;
};

namespace detail {
inline bool write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  return static_cast<bool>(out);
}

// In the child: a private mount namespace with a tmpfs at `dir`; "" or why not.
inline std::string mount_tmpfs(const std::string& dir, size_t bytes) {
  const uid_t uid = geteuid();
  const gid_t gid = getegid();
  if (uid != 0) {
    if (unshare(CLONE_NEWUSER | CLONE_NEWNS) != 0)
      return std::string("not root and no user namespace (unshare: ") + std::strerror(errno) + ")";
    write_file("/proc/self/setgroups", "deny");
    if (!write_file("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1") ||
        !write_file("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1"))
      return "cannot map the user into a user namespace";
  } else if (unshare(CLONE_NEWNS) != 0) {
    return std::string("cannot make a mount namespace (unshare: ") + std::strerror(errno) + ")";
  }
  // Mounts made here stay in this namespace.
  if (mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0)
    return std::string("cannot make mounts private: ") + std::strerror(errno);
  const std::string options = "size=" + std::to_string(bytes);
  if (mount("tmpfs", dir.c_str(), "tmpfs", 0, options.c_str()) != 0)
    return std::string("cannot mount a tmpfs: ") + std::strerror(errno);
  return "";
}
}  // namespace detail

/// Runs `write(dir)` in a child process with `dir` a tmpfs of `bytes` bytes.
inline FullDiskResult on_full_disk(size_t bytes, const std::function<void(const std::string& dir)>& write) {
  namespace stdfs = std::filesystem;
  const stdfs::path dir = stdfs::temp_directory_path() / ("egowam_full_disk_" + std::to_string(getpid()));
  stdfs::create_directories(dir);
  int pipe_fd[2];
  if (pipe(pipe_fd) != 0) return {std::string("pipe: ") + std::strerror(errno), "", {}};
  const pid_t child = fork();
  if (child == 0) {
    close(pipe_fd[0]);
    std::ostringstream report;
    const std::string why = detail::mount_tmpfs(dir.string(), bytes);
    if (!why.empty()) {
      report << "SKIP " << why << "\n";
    } else {
      std::string error;
      try {
        write(dir.string());
      } catch (const Error& e) {
        error = e.what();
      } catch (const std::exception& e) {
        error = std::string("NOT AN EGOWAM ERROR: ") + e.what();
      }
      for (char& c : error)
        if (c == '\n') c = ' ';
      report << "ERROR " << error << "\n";
      std::error_code ec;
      for (auto it = stdfs::recursive_directory_iterator(dir, ec); it != stdfs::recursive_directory_iterator();
           it.increment(ec))
        report << "LEFT " << stdfs::relative(it->path(), dir).string() << "\n";
    }
    const std::string text = report.str();
    ssize_t ignored = ::write(pipe_fd[1], text.data(), text.size());
    (void)ignored;
    _exit(0);
  }
  close(pipe_fd[1]);
  std::string text;
  char buffer[4096];
  for (ssize_t n; (n = read(pipe_fd[0], buffer, sizeof(buffer))) > 0;) text.append(buffer, static_cast<size_t>(n));
  close(pipe_fd[0]);
  int status = 0;
  waitpid(child, &status, 0);
  std::error_code ec;
  stdfs::remove_all(dir, ec);
  FullDiskResult result;
  if (WIFSIGNALED(status))
    result.error = "NOT AN EGOWAM ERROR: the write died of signal " + std::to_string(WTERMSIG(status));
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("SKIP ", 0) == 0) result.skip_reason = line.substr(5);
    if (line.rfind("ERROR ", 0) == 0) result.error = line.substr(6);
    if (line.rfind("LEFT ", 0) == 0) result.leftovers.push_back(line.substr(5));
  }
  return result;
}

}  // namespace egowam::testing
