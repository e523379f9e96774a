#pragma once
// A pid no process has, for tests of what killed processes leave behind.
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

namespace egowam::testing {

/// A child that has exited and been reaped: its pid belongs to no process (until reused).
inline pid_t dead_pid() {
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);
  return child;
}

}  // namespace egowam::testing
