#include "egowam/train/distributed.h"

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/core/subprocess.h"

namespace egowam::train {

namespace {

int parse_count(const char* name, const char* value, int min) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(value, &end, 10);
  check(errno == 0 && end != value && *end == '\0' && v >= min && v <= 1 << 20, "train: environment ", name, "='",
        value, "' is not an integer >= ", min);
  return static_cast<int>(v);
}

// A free TCP port on the loopback interface (the kernel's choice; released again at once).
int free_loopback_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  check(fd >= 0, "train --nproc: cannot open a socket to find a free port: ", std::strerror(errno));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
                  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0;
  ::close(fd);
  check(ok, "train --nproc: cannot find a free loopback port: ", std::strerror(errno));
  return ntohs(addr.sin_port);
}

}  // namespace

std::string first_host(const std::string& nodelist) {
  // "a[01-03,7],b" -> "a01"; "a,b" -> "a"; "a" -> "a".
  const size_t comma = nodelist.find(',');
  const size_t bracket = nodelist.find('[');
  if (bracket == std::string::npos || (comma != std::string::npos && comma < bracket))
    return nodelist.substr(0, comma);
  const size_t end = nodelist.find_first_of("-,]", bracket + 1);
  if (end == std::string::npos || end == bracket + 1) return "";
  return nodelist.substr(0, bracket) + nodelist.substr(bracket + 1, end - bracket - 1);
}

WorldInfo world_from_environment(const std::function<const char*(const char*)>& getenv_fn) {
  auto get = [&](const char* name) -> const char* {
    const char* v = getenv_fn ? getenv_fn(name) : std::getenv(name);
    return v && *v ? v : nullptr;
  };
  WorldInfo w;
  const char *rank = get("RANK"), *size = get("WORLD_SIZE"), *local = get("LOCAL_RANK");
  const char* rank_name = "RANK";
  const char* size_name = "WORLD_SIZE";
  const char* local_name = "LOCAL_RANK";
  if (rank || size) {
    w.source = "torchrun";
  } else if (get("SLURM_PROCID") && get("SLURM_NTASKS")) {
    w.source = "slurm";
    rank = get("SLURM_PROCID");
    size = get("SLURM_NTASKS");
    local = get("SLURM_LOCALID");
    rank_name = "SLURM_PROCID";
    size_name = "SLURM_NTASKS";
    local_name = "SLURM_LOCALID";
  } else {
    return w;  // one process
  }
  check(rank && size, "train: environment sets ", rank ? rank_name : size_name, " but not ", rank ? size_name : rank_name,
        " (a launcher sets both)");
  w.world_size = parse_count(size_name, size, 1);
  w.rank = parse_count(rank_name, rank, 0);
  check(w.rank < w.world_size, "train: environment ", rank_name, "=", w.rank, " is not below ", size_name, "=",
        w.world_size);
  w.local_rank = local ? parse_count(local_name, local, 0) : w.rank;
  if (const char* addr = get("MASTER_ADDR")) {
    w.master_addr = addr;
  } else if (w.world_size > 1 && w.source == "slurm") {
    // Under srun: task 0 runs on the step's first node (srun's default block distribution).
    const char* nodes = get("SLURM_STEP_NODELIST") ? get("SLURM_STEP_NODELIST") : get("SLURM_JOB_NODELIST");
    check(nodes, "train: SLURM_NTASKS=", w.world_size, " but neither MASTER_ADDR nor SLURM_JOB_NODELIST is set (set "
          "MASTER_ADDR to the first node's address, e.g. $(scontrol show hostnames \"$SLURM_JOB_NODELIST\" | head -n1))");
    w.master_addr = first_host(nodes);
    check(!w.master_addr.empty(), "train: cannot read the first node of SLURM_JOB_NODELIST='", nodes,
          "'; set MASTER_ADDR");
    // A port of the job's own, so that two jobs sharing a node do not meet.
    if (const char* job = get("SLURM_JOB_ID")) w.master_port = 20000 + static_cast<int>(parse_count("SLURM_JOB_ID", job, 0) % 20000);
  }
  if (const char* agent = get("TORCHELASTIC_USE_AGENT_STORE"))
    w.launcher_store = std::string(agent) == "True" || std::string(agent) == "true" || std::string(agent) == "1";
  if (const char* port = get("MASTER_PORT")) {
    w.master_port = parse_count("MASTER_PORT", port, 1);
    check(w.master_port <= 65535, "train: environment MASTER_PORT=", port, " is not a TCP port (1-65535)");
  }
  return w;
}

int launch_local(const LaunchOptions& options) {
  check(options.nproc >= 1, "train: --nproc ", options.nproc, " must be at least 1");
  const int port = free_loopback_port();
  log_info("train: starting ", options.nproc, " ranks on 127.0.0.1:", port);
  std::vector<pid_t> pids;
  for (int r = 0; r < options.nproc; ++r) {
    SpawnOptions spawn_options;
    spawn_options.args = options.args;
    spawn_options.env = {{"RANK", std::to_string(r)},
                         {"LOCAL_RANK", std::to_string(r)},
                         {"WORLD_SIZE", std::to_string(options.nproc)},
                         {"LOCAL_WORLD_SIZE", std::to_string(options.nproc)},
                         {"MASTER_ADDR", "127.0.0.1"},
                         {"MASTER_PORT", std::to_string(port)}};
    const pid_t pid = spawn(spawn_options);  // a rank does not outlive its launcher
    pids.push_back(pid);
  }
  // Wait for every rank; the first failure is reported and the rest get grace_s to stop.
  int failed_rank = -1;
  std::vector<bool> done(pids.size(), false);
  size_t remaining = pids.size();
  auto failed_at = std::chrono::steady_clock::now();
  bool killed = false;
  while (remaining > 0) {
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, failed_rank >= 0 ? WNOHANG : 0);
    if (pid < 0 && errno == EINTR) continue;
    if (pid < 0) break;
    if (pid == 0) {  // a failure is pending: wait out the grace period, then kill the rest
      if (!killed && std::chrono::duration<double>(std::chrono::steady_clock::now() - failed_at).count() > options.grace_s) {
        for (size_t i = 0; i < pids.size(); ++i)
          if (!done[i]) ::kill(pids[i], SIGKILL);
        log_message(LogLevel::kError, detail::concat("train: killed the ranks still running ", options.grace_s,
                                                     " s after rank ", failed_rank, " failed"));
        killed = true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      continue;
    }
    for (size_t i = 0; i < pids.size(); ++i) {
      if (pids[i] != pid) continue;
      done[i] = true;
      --remaining;
      const bool ok = exited_cleanly(status);
      if (!ok && failed_rank < 0) {
        failed_rank = static_cast<int>(i);
        failed_at = std::chrono::steady_clock::now();
        log_message(LogLevel::kError, detail::concat("train: rank ", i, " (pid ", pid, ") ", describe_exit(status),
                                                     "; stopping the other ranks"));
      }
    }
  }
  return failed_rank < 0 ? 0 : 1;
}

}  // namespace egowam::train
