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
  /// every collective, and the rendezvous itself, fails after `timeout`. Collectives run on Gloo;
  /// with `nccl` (nccl_available() builds only), those on CUDA tensors run on NCCL instead.
  ProcessGroup(const WorldInfo& world, std::chrono::milliseconds timeout, bool nccl = false);
  ~ProcessGroup();

  int rank() const { return world_.rank; }
  int size() const { return world_.world_size; }
  int local_rank() const { return world_.local_rank; }

  /// Rank 0's values into every rank's tensors, in place.
  void broadcast(const std::vector<torch::Tensor>& tensors, const std::string& what);
  /// Sum over the ranks, in place.
  void all_reduce_sum(torch::Tensor& t, const std::string& what);
  void barrier(const std::string& what);
  /// Every rank says whether its part of `what` succeeded; when one did not, every rank throws
  /// (the failed rank its own error before it gets here, the others one naming it).
  void agree(bool ok, const std::string& what);
  /// Throws on every rank unless `value` is the same on all of them.
  void check_same(double value, const std::string& what);

 private:
  friend class GradientAverager;
  [[noreturn]] void collective_failed(const std::string& what, const std::exception& e) const;
  std::string peers_status() const;

  struct Impl;  // the c10d store and group
  WorldInfo world_;
  std::chrono::milliseconds timeout_;
  std::unique_ptr<Impl> impl_;
  std::vector<std::pair<std::string, int>> peers_;  // rank -> (hostname, pid)
  std::string hostname_;
};

/// The mean over the ranks of the trained gradients: FlatAdamW's flat buffer, of which the
/// parameters' .grad are views (`params`, FlatAdamW::trained()). It is all-reduced in buckets,
/// consecutive slices of at most `bucket_bytes`, each on its own and concurrently. With `overlap`,
/// a bucket's all-reduce starts inside the backward that arm() precedes, as soon as the backward
/// has accumulated every parameter overlapping it (post-hooks on the parameters' gradient
/// accumulators). The buckets start in one order on every rank, the last first (the order the
/// backward reaches them): a bucket ready early waits for the ones before it in that order. So
/// the ranks' collectives match whatever each one's backward does first. finish() starts the
/// rest, waits for every bucket and divides by the world size. The result is the same bits with
/// or without overlap. Every rank must have the same number of values (checked at construction).
class GradientAverager {
 public:
  GradientAverager(ProcessGroup& group, torch::Tensor flat, const std::vector<torch::Tensor>& params,
                   int64_t bucket_bytes, bool overlap);
  ~GradientAverager();
  GradientAverager(const GradientAverager&) = delete;
  GradientAverager& operator=(const GradientAverager&) = delete;

  /// Before a backward whose accumulation is the step's whole gradient (not a sharded step's
  /// first shard): its buckets may start inside it. A no-op without overlap.
  void arm();
  /// After the backward: every bucket averaged, in place. Throws one line naming a dead rank.
  void finish();

  int buckets() const;
  /// Buckets of the last finish() that had started inside the backward.
  int started_in_backward() const;

  struct State;  // process_group.cpp (its hooks hold a pointer to it)

 private:
  std::unique_ptr<State> state_;
};

}  // namespace egowam::train
