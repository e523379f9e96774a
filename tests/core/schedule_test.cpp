#include "egowam/core/schedule.h"

#include <gtest/gtest.h>

namespace egowam {
namespace {

TEST(Schedule, WarmupRampsLinearlyThenCosineReachesTheFloor) {
  ScheduleOptions o{1.0, 10, 110, 0.1};
  EXPECT_DOUBLE_EQ(learning_rate(o, 0), 0.1);
  EXPECT_DOUBLE_EQ(learning_rate(o, 4), 0.5);
  EXPECT_DOUBLE_EQ(learning_rate(o, 10), 1.0);
  EXPECT_NEAR(learning_rate(o, 109), 0.1, 1e-12);
  // Halfway through the decay the cosine is at the midpoint of [floor, base].
  EXPECT_NEAR(learning_rate(o, 10 + 99 / 2.0), 0.55, 1e-2);
  for (int s = 11; s < 110; ++s) EXPECT_LE(learning_rate(o, s), learning_rate(o, s - 1) + 1e-15);
}

}  // namespace
}  // namespace egowam
