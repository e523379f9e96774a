#pragma once
// Starting copies of this program as child processes (the local launcher of data-parallel
// ranks, the study's concurrent stages) and describing how they ended. Torch-free.
#include <sys/types.h>

#include <string>
#include <utility>
#include <vector>

namespace egowam {

struct SpawnOptions {
  /// The program; empty: this one (/proc/self/exe).
  std::string program;
  /// argv[1..].
  std::vector<std::string> args;
  /// Variables set (or replaced) in the child's environment; the rest is inherited.
  std::vector<std::pair<std::string, std::string>> env;
  /// Where the child's stdout and stderr go (created or truncated); empty: inherited.
  std::string log;
};

/// Starts the child and returns its pid. The child gets SIGTERM when this process dies, so
/// none outlives its parent. Everything it needs is prepared before fork (no allocation in
/// the child). A log that cannot be opened or a failed fork is a one-line error.
pid_t spawn(const SpawnOptions& options);

/// "exited with status N" or "was killed by signal N (NAME)" for a waitpid status.
std::string describe_exit(int status);
bool exited_cleanly(int status);

/// The last non-empty line of a text file ("" when it has none or cannot be read): a failed
/// child's error line.
std::string last_line(const std::string& path);

}  // namespace egowam
