#include "egowam/core/prefetch.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <random>
#include <stdexcept>

namespace egowam {
namespace {

// Items take random time so workers finish out of order; next() must still be in step order.
int64_t slow_square(int64_t step) {
  std::mt19937 rng(static_cast<uint32_t>(step));
  std::this_thread::sleep_for(std::chrono::microseconds(rng() % 2000));
  return step * step;
}

TEST(OrderedPrefetcher, HandsOutItemsInStepOrderFromAnyStart) {
  for (int64_t first : {0, 17}) {
    OrderedPrefetcher<int64_t> prefetch(slow_square, first, /*workers=*/4, /*depth=*/6);
    for (int64_t step = first; step < first + 50; ++step) EXPECT_EQ(prefetch.next(), step * step);
  }
}

TEST(OrderedPrefetcher, AWorkerErrorIsRethrownAtItsStep) {
  OrderedPrefetcher<int64_t> prefetch(
      [](int64_t step) -> int64_t {
        if (step == 3) throw std::runtime_error("bad episode at step 3");
        return step;
      },
      0, 2, 4);
  for (int64_t step = 0; step < 3; ++step) EXPECT_EQ(prefetch.next(), step);
  EXPECT_THROW(prefetch.next(), std::runtime_error);
}

// With an end step the workers make nothing at or past it, however far ahead they may run.
TEST(OrderedPrefetcher, MakesNothingAtOrPastTheEndStep) {
  std::atomic<int64_t> made{0}, highest{-1};
  {
    OrderedPrefetcher<int64_t> prefetch(
        [&](int64_t step) {
          ++made;
          for (int64_t h = highest.load(); step > h && !highest.compare_exchange_weak(h, step);) {
          }
          return step;
        },
        2, /*workers=*/3, /*depth=*/16, /*end=*/7);
    for (int64_t step = 2; step < 7; ++step) EXPECT_EQ(prefetch.next(), step);
  }
  EXPECT_EQ(made.load(), 5);
  EXPECT_EQ(highest.load(), 6);
}

}  // namespace
}  // namespace egowam
