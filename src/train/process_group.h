#pragma once
// The trainer's view of a c10d process group (train/distributed.h): rendezvous, parameter
// broadcast, bucketed gradient averaging, and collectives that fail with one line naming the
// rank that died instead of hanging. Internal to the training area.
#include <torch/torch.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "egowam/train/distributed.h"

namespace egowam::train {

class ProcessGroup {
 public:
  /// Rendezvous of world.world_size ranks at world.master_addr:master_port (rank 0 serves it);
  /// every collective, and the rendezvous itself, fails after `timeout`.
  ProcessGroup(const WorldInfo& world, std::chrono::milliseconds timeout);
  ~ProcessGroup();

  int rank() const { return world_.rank; }
  int size() const { return world_.world_size; }
  int local_rank() const { return world_.local_rank; }

  /// Rank 0's values into every rank's tensors, in place.
  void broadcast(const std::vector<torch::Tensor>& tensors, const std::string& what);
  /// The mean over the ranks of `flat` (every trained gradient, FlatAdamW::flat_grad()), in
  /// place, in slices of at most `bucket_bytes` whose all-reduces run concurrently. Every rank
  /// must have the same size (checked once).
  void average_gradients(torch::Tensor& flat, int64_t bucket_bytes);
  /// Sum over the ranks, in place.
  void all_reduce_sum(torch::Tensor& t, const std::string& what);
  void barrier(const std::string& what);
  /// Every rank says whether its part of `what` succeeded; when one did not, every rank throws
  /// (the failed rank its own error before it gets here, the others one naming it).
  void agree(bool ok, const std::string& what);
  /// Throws on every rank unless `value` is the same on all of them.
  void check_same(double value, const std::string& what);

 private:
  [[noreturn]] void collective_failed(const std::string& what, const std::exception& e) const;
  std::string peers_status() const;

  struct Impl;  // the c10d store and group
  WorldInfo world_;
  std::chrono::milliseconds timeout_;
  std::unique_ptr<Impl> impl_;
  std::vector<std::pair<std::string, int>> peers_;  // rank -> (hostname, pid)
  std::string hostname_;
};

}  // namespace egowam::train
