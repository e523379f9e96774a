#include "egowam/model/parallel.h"

#include <ATen/Parallel.h>
#include <c10/core/GradMode.h>
#include <c10/core/InferenceMode.h>

#include <omp.h>

#include <atomic>
#include <exception>

#include "egowam/core/error.h"

#ifndef _OPENMP
#error "src/model/parallel.cpp must be compiled with OpenMP (src/model/sources.cmake)"
#endif

namespace egowam::model {
namespace {
// LibTorch sets a thread's OpenMP count to its global one the first time the thread asks for it
// (lazy_init_num_threads, whose thread-local "done" flag is an inline function's): done here
// first, so that a count set after it stays. The flag comes twice where LibTorch keeps its own
// copy: 1.13 exports it, so this binary and the library share one; 2.x hides it (Debian's 2.6
// does), so this binary's parallel_for inits its copy and the library's first get_num_threads
// inits the other, each resetting the count.
void init_thread_count_here() {
  at::internal::lazy_init_num_threads();  // this binary's flag
  (void)at::get_num_threads();            // the library's (the same one where it is exported)
}

// OpenMP's count for the rest of this thread's task: 1. Inside a team it is still the caller's:
// oneDNN would build primitives for that many threads and run them on one, and those that wait
// at their own barrier (the convolutions' weight gradients) would wait for ever.
void one_thread_here() {
  init_thread_count_here();
  omp_set_num_threads(1);
}

// Runs `f` as a task on this worker: one OpenMP thread and the caller's autograd modes.
template <typename F>
void as_task(bool grad, bool inference, F&& f) {
  one_thread_here();
  c10::InferenceMode inference_guard(inference);
  c10::AutoGradMode grad_guard(grad && !inference);
  f();
}

}  // namespace

void run_concurrently(const std::vector<std::function<void()>>& tasks) {
  const bool grad = c10::GradMode::is_enabled(), inference = c10::InferenceMode::is_enabled();
  at::parallel_for(0, static_cast<int64_t>(tasks.size()), 1, [&](int64_t begin, int64_t end) {
    as_task(grad, inference, [&] {
      for (int64_t i = begin; i < end; ++i) tasks[static_cast<size_t>(i)]();
    });
  });
}

void run_side_by_side(const std::vector<std::function<void()>>& tasks) {
  if (tasks.empty()) return;
  const int n = static_cast<int>(tasks.size());
  const bool grad = c10::GradMode::is_enabled(), inference = c10::InferenceMode::is_enabled();
  std::vector<std::exception_ptr> errors(tasks.size());
  std::atomic<int> team{0};
  IntraOpThreads one(1);  // what the team inherits (see below)
  // One OpenMP team of exactly n threads: every LibTorch, oneDNN and BLAS call inside runs on
  // its own thread (a parallel region does not nest).
#pragma omp parallel num_threads(n)
  {
    const int i = omp_get_thread_num();
    if (i == 0) team = omp_get_num_threads();
#pragma omp barrier
    if (team == n) {
      try {
        as_task(grad, inference, tasks[static_cast<size_t>(i)]);
      } catch (...) {
        errors[static_cast<size_t>(i)] = std::current_exception();
      }
    }
  }
  check(team == n, "run_side_by_side: OpenMP gave a team of ", team.load(), " threads for ", n, " tasks");
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

// OpenMP's own setting (the calling thread's), which at::parallel_for, oneDNN and the OpenMP
// OpenBLAS all read: at::set_num_threads would also rebuild LibTorch's pthreadpool each time,
// which made a per-task inference of sim-small take 10 ms instead of 3.
IntraOpThreads::IntraOpThreads(int threads) {
  if (threads <= 0) return;
  init_thread_count_here();  // else LibTorch's first call on this thread would undo the count set here
  if (threads == omp_get_max_threads()) return;
  previous_ = omp_get_max_threads();
  omp_set_num_threads(threads);
}

IntraOpThreads::~IntraOpThreads() {
  if (previous_ > 0) omp_set_num_threads(previous_);
}

}  // namespace egowam::model
