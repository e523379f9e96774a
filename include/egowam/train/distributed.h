#pragma once
// Data-parallel training on PyTorch's c10d process groups (the engine torchrun / DDP use):
// ProcessGroupGloo over TCP for CPU tensors, and for CUDA tensors either ProcessGroupNCCL
// (train.dist.backend: nccl, or auto on CUDA, in a build against a CUDA LibTorch where nccl.h was
// found: nccl_available()) or Gloo through host copies. Every rank holds the whole model;
// parameters are broadcast from rank 0 at the start, gradients averaged in buckets after each
// backward, so every rank takes the same optimiser step and holds the same weights (checked
// every train.dist.check_every steps).
//
// Who is who comes from the launcher's environment, torchrun's names first, then SLURM's:
//   RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT      (torchrun, `egowam train --nproc`)
//   SLURM_PROCID, SLURM_NTASKS, SLURM_LOCALID + MASTER_ADDR, MASTER_PORT  (srun)
// Rank 0 serves the rendezvous (a c10d TCPStore) on MASTER_ADDR:MASTER_PORT. Under srun without
// MASTER_ADDR, it is the step's first node (SLURM_STEP_NODELIST, else SLURM_JOB_NODELIST: task 0
// runs there under srun's default distribution) and, without MASTER_PORT, the port is
// 20000 + SLURM_JOB_ID mod 20000 (two jobs sharing a node do not meet): plain
// `srun -n N egowam train ...` needs nothing set.
//
// Torch-free header: the CLI includes it.
#include <functional>
#include <string>
#include <vector>

namespace egowam::train {

struct WorldInfo {
  int rank = 0, world_size = 1, local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  /// Where it came from: "none" (one process), "torchrun" or "slurm".
  std::string source = "none";
  /// The launcher already serves the rendezvous store at MASTER_ADDR:MASTER_PORT (torchrun's
  /// agent, TORCHELASTIC_USE_AGENT_STORE=True): rank 0 connects to it instead of serving one.
  bool launcher_store = false;
  bool distributed() const { return world_size > 1; }
};

/// Whether this build has ProcessGroupNCCL (CMake's EGOWAM_NCCL, src/train/sources.cmake).
bool nccl_available();

/// The launcher's variables (above). A malformed or inconsistent value is a one-line error
/// naming the variable and value. `getenv` is replaceable for tests.
WorldInfo world_from_environment(const std::function<const char*(const char*)>& getenv = {});
/// The first host of a SLURM node list ("gpu[03-05,9],cpu1" -> "gpu03"); "" when unreadable.
std::string first_host(const std::string& nodelist);

struct LaunchOptions {
  int nproc = 2;
  /// The arguments each rank runs this program with (argv[1..], without --nproc).
  std::vector<std::string> args;
  /// Seconds the other ranks get to stop on their own after one failed before they are killed.
  double grace_s = 10;
};

/// `egowam ... --nproc N`: starts N copies of this program (/proc/self/exe) on this machine with
/// torchrun's variables (RANK, WORLD_SIZE, LOCAL_RANK, LOCAL_WORLD_SIZE, MASTER_ADDR=127.0.0.1,
/// MASTER_PORT a free port) and waits for them. When one exits non-zero or is killed, it says
/// which (one line), gives the others grace_s to stop and kills the rest. Returns 0 when every
/// rank succeeded, else 1.
int launch_local(const LaunchOptions& options);

}  // namespace egowam::train
