#pragma once
// `egowam bench train`: data-parallel scaling on this machine. Trains the same config as 1 and
// as N local ranks (`egowam train --nproc`, one intra-op thread per rank) on a generated
// synthetic dataset and reports steps/s, samples/s, the scaling efficiency (samples/s of N
// ranks over N x one rank's) and the gradient all-reduce time per step. Torch-free: it runs
// the egowam binary.
#include <cstdint>
#include <string>
#include <vector>

namespace egowam::train {

struct TrainBenchOptions {
  std::string binary;                 ///< the egowam executable to run
  std::string config = "sim-small";   ///< training preset or YAML
  std::vector<std::string> overrides; ///< extra key=value for every run
  std::vector<int> nproc = {1, 2};
  int threads_per_rank = 1;
  int64_t steps = 60;                 ///< steps per run; the first fifth is not timed
  int episodes = 8;                   ///< synthetic episodes per embodiment
  std::string dir;                    ///< working folder (default: a temporary one, removed after)
};

/// Runs the benchmark; returns the report (a Markdown table and how it was measured).
std::string run_train_bench(const TrainBenchOptions& options);

}  // namespace egowam::train
