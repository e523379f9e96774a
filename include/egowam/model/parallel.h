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

/// How inference uses the intra-op threads (process-wide; bench model's --inference-threads sets
/// it). kPerOp: every op on all the threads (LibTorch's way), the stems one after the other;
/// kPerTask: every op on one thread, and the ego and wrist stems side by side, one thread each;
/// kAuto: kPerTask where a stem's work per image is small enough that splitting each op costs
/// more than it gains (WamImpl::per_task). Training always runs per op.
enum class InferenceThreads { kAuto, kPerOp, kPerTask };
void set_inference_threads(InferenceThreads mode);
InferenceThreads inference_threads();
/// "auto" | "per-op" | "per-task"; anything else is a one-line error naming the value.
InferenceThreads parse_inference_threads(const std::string& name);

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
