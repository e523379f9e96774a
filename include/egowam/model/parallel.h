#pragma once
// Independent pieces of work on LibTorch's intra-op threads (OpenMP), each piece on one thread.
// Torch-free header.
//
// at::parallel_for is a header template whose `#pragma omp parallel` makes threads only in files
// compiled with -fopenmp; src/model/sources.cmake compiles this file (and attention.cpp) so.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace egowam::model {

/// Runs every task, up to one per intra-op thread at a time, and returns when all are done.
/// Each task runs with the caller's grad mode and inference mode (thread-local state the
/// OpenMP workers would not have otherwise), and its own LibTorch calls run single-threaded (a
/// parallel region does not nest). The first exception a task throws is rethrown here.
void run_concurrently(const std::vector<std::function<void()>>& tasks);

/// Runs every task at once, each on its own thread (the first on the caller's, the others on
/// fresh ones) with one OpenMP thread and the caller's LibTorch thread-local state (grad mode,
/// inference mode), and returns when all are done; the first task's exception (in task order)
/// is rethrown here. Unlike run_concurrently the tasks never run one after another, so they may
/// wait for each other.
void run_side_by_side(const std::vector<std::function<void()>>& tasks);

/// Sets LibTorch's intra-op threads to `threads` for its lifetime and restores them after;
/// 0 leaves them as they are.
class IntraOpThreads {
 public:
  explicit IntraOpThreads(int threads);
  ~IntraOpThreads();
  IntraOpThreads(const IntraOpThreads&) = delete;
  IntraOpThreads& operator=(const IntraOpThreads&) = delete;

 private:
  int previous_ = 0;
};

}  // namespace egowam::model
