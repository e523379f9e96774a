#pragma once
// Background prefetch with a deterministic order: item `step` is always make(step), built by
// one of N worker threads, and next() hands items out in step order. Because an item depends
// only on its step (the loader seeds its sampling from (seed, step)), a resumed run that starts
// at step n sees exactly the batches an uninterrupted run saw. A worker's exception is rethrown
// by next() for the step that failed. Used by the training loader (batches) and by simulator
// collection (demonstrations, one seed per step).
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

namespace egowam {

template <typename T>
class OrderedPrefetcher {
 public:
  /// `depth`: how many steps ahead of the consumer the workers may run; `end`: the first step
  /// never made (next() must not be called for it).
  OrderedPrefetcher(std::function<T(int64_t)> make, int64_t first_step, int workers, int depth,
                    int64_t end = std::numeric_limits<int64_t>::max())
      : make_(std::move(make)), next_claim_(first_step), next_out_(first_step), end_(end), depth_(std::max(1, depth)) {
    for (int i = 0; i < std::max(1, workers); ++i) threads_.emplace_back([this] { work(); });
  }
  ~OrderedPrefetcher() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    for (auto& t : threads_) t.join();
  }
  OrderedPrefetcher(const OrderedPrefetcher&) = delete;
  OrderedPrefetcher& operator=(const OrderedPrefetcher&) = delete;

  /// The item of the next step; blocks until it is ready. `waited_s` (if given) receives
  /// how long the consumer waited, for the loader-vs-trainer benchmark.
  T next(double* waited_s = nullptr) {
    auto start = std::chrono::steady_clock::now();
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return ready_.count(next_out_) || errors_.count(next_out_); });
    if (waited_s) *waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (auto it = errors_.find(next_out_); it != errors_.end()) {
      std::exception_ptr error = it->second;
      stop_ = true;
      cv_.notify_all();
      std::rethrow_exception(error);
    }
    T item = std::move(ready_.at(next_out_));
    ready_.erase(next_out_);
    ++next_out_;
    cv_.notify_all();
    return item;
  }

 private:
  void work() {
    while (true) {
      int64_t step;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [&] { return stop_ || next_claim_ < next_out_ + depth_; });
        if (stop_ || next_claim_ >= end_) return;
        step = next_claim_++;
      }
      try {
        T item = make_(step);
        std::lock_guard<std::mutex> lock(mutex_);
        ready_.emplace(step, std::move(item));
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        errors_.emplace(step, std::current_exception());
      }
      cv_.notify_all();
    }
  }

  std::function<T(int64_t)> make_;
  int64_t next_claim_, next_out_, end_;
  int depth_;
  bool stop_ = false;
  std::map<int64_t, T> ready_;
  std::map<int64_t, std::exception_ptr> errors_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<std::thread> threads_;
};

}  // namespace egowam
