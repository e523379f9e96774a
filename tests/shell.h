#pragma once
// Running a helper program from a test: the independent implementations the format tests
// compare against (Python for Zarr, Node.js for Parquet).
#include <sys/wait.h>

#include <cstdio>
#include <string>
#include <utility>

#include "egowam/core/fs.h"

namespace egowam::testing {

/// A path inside the source tree.
inline std::string source_path(const std::string& rel) { return fs::join(EGOWAM_SOURCE_DIR, rel); }

/// Runs a shell command; returns its exit status and its stdout (+ stderr when `merge_stderr`).
inline std::pair<int, std::string> run_command(const std::string& command, bool merge_stderr = true) {
  std::string out;
  FILE* pipe = popen((merge_stderr ? command + " 2>&1" : command).c_str(), "r");
  if (!pipe) return {-1, ""};
  char buffer[4096];
  while (size_t n = fread(buffer, 1, sizeof(buffer), pipe)) out.append(buffer, n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

}  // namespace egowam::testing
