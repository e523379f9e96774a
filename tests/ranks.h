#pragma once
// Data-parallel ranks started by a test: a free loopback port for the rendezvous, a rank as a
// process with the launcher's variables (torchrun's names), and a bounded wait for it.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace egowam::testing {

/// A loopback TCP port nothing listens on now.
inline int free_loopback_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(addr);
  ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(fd);
  return ntohs(addr.sin_port);
}

struct RankLaunch {
  std::string program;            // the executable
  std::vector<std::string> args;  // argv[1..]
  int rank = 0, world_size = 2, port = 0;
  std::vector<std::string> env;   // NAME=value, besides the launcher's variables
  std::string log;                // stderr goes here
  bool stdout_to_log = false;     // else stdout goes to /dev/null
};

/// Starts one rank: this process's environment without its launcher variables (and without the
/// names in `launch.env`), then RANK, LOCAL_RANK, WORLD_SIZE, MASTER_ADDR=127.0.0.1, MASTER_PORT
/// and `launch.env`. A failed start is a test failure (and -1).
inline pid_t spawn_rank(const RankLaunch& launch) {
  std::vector<std::string> env = {"RANK=" + std::to_string(launch.rank), "LOCAL_RANK=" + std::to_string(launch.rank),
                                  "WORLD_SIZE=" + std::to_string(launch.world_size), "MASTER_ADDR=127.0.0.1",
                                  "MASTER_PORT=" + std::to_string(launch.port)};
  env.insert(env.end(), launch.env.begin(), launch.env.end());
  auto replaced = [&](const std::string& entry) {  // a name set above
    for (const auto& e : env) {
      const size_t name = e.find('=') + 1;
      if (entry.compare(0, name, e, 0, name) == 0) return true;
    }
    return false;
  };
  for (char** e = environ; *e; ++e) {
    const std::string s = *e;
    if (!replaced(s) && s.rfind("MASTER_", 0) != 0) env.push_back(s);
  }
  std::vector<char*> envp, argv;
  for (auto& s : env) envp.push_back(s.data());
  envp.push_back(nullptr);
  std::vector<std::string> args = {launch.program};
  args.insert(args.end(), launch.args.begin(), launch.args.end());
  for (auto& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 2, launch.log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (launch.stdout_to_log)
    posix_spawn_file_actions_adddup2(&actions, 2, 1);
  else
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, launch.program.c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  EXPECT_EQ(rc, 0) << "cannot start " << launch.program << " as rank " << launch.rank;
  return rc == 0 ? pid : -1;
}

/// The wait status of `pid` within `seconds`; -1 when it ran longer (it is then killed), or when
/// `pid` is no process (a failed start: kill(-1) would signal every process).
inline int wait_for(pid_t pid, double seconds) {
  if (pid <= 0) return -1;
  const auto start = std::chrono::steady_clock::now();
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < seconds) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) return status;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  return -1;
}

}  // namespace egowam::testing
