#include "egowam/model/parallel.h"

#include <ATen/Parallel.h>
#include <c10/core/GradMode.h>
#include <c10/core/InferenceMode.h>

#include <omp.h>

#include <atomic>

#include "egowam/core/error.h"

#ifndef _OPENMP
#error "src/model/parallel.cpp must be compiled with OpenMP (src/model/sources.cmake)"
#endif

namespace egowam::model {
namespace {
std::atomic<InferenceThreads> g_inference{InferenceThreads::kAuto};
}  // namespace

void run_concurrently(const std::vector<std::function<void()>>& tasks) {
  const bool grad = c10::GradMode::is_enabled(), inference = c10::InferenceMode::is_enabled();
  at::parallel_for(0, static_cast<int64_t>(tasks.size()), 1, [&](int64_t begin, int64_t end) {
    c10::InferenceMode inference_guard(inference);
    c10::AutoGradMode grad_guard(grad && !inference);
    for (int64_t i = begin; i < end; ++i) tasks[static_cast<size_t>(i)]();
  });
}

void set_inference_threads(InferenceThreads mode) { g_inference.store(mode); }
InferenceThreads inference_threads() { return g_inference.load(); }

InferenceThreads parse_inference_threads(const std::string& name) {
  if (name == "auto") return InferenceThreads::kAuto;
  if (name == "per-op") return InferenceThreads::kPerOp;
  if (name == "per-task") return InferenceThreads::kPerTask;
  fail("inference threads '", name, "': expected auto, per-op or per-task");
}

// OpenMP's own setting (the calling thread's), which at::parallel_for, oneDNN and the OpenMP
// OpenBLAS all read: at::set_num_threads would also rebuild LibTorch's pthreadpool each time,
// which made a per-task inference of sim-small take 10 ms instead of 3.
IntraOpThreads::IntraOpThreads(int threads) {
  if (threads <= 0 || threads == omp_get_max_threads()) return;
  previous_ = omp_get_max_threads();
  omp_set_num_threads(threads);
}

IntraOpThreads::~IntraOpThreads() {
  if (previous_ > 0) omp_set_num_threads(previous_);
}

}  // namespace egowam::model
