#include "egowam/core/log.h"

#include <gtest/gtest.h>

#include "egowam/core/runtime.h"

namespace egowam {
namespace {

TEST(FormatDuration, UnitsSwitchAtMinuteAndHour) {
  EXPECT_EQ(format_duration(4.25), "4.2s");
  EXPECT_EQ(format_duration(65), "1m05s");
  EXPECT_EQ(format_duration(3723), "1h02m03s");
  EXPECT_EQ(format_duration(-1), "--");
}

TEST(Progress, CountsTicks) {
  set_log_level(LogLevel::kWarn);
  Progress progress("test", 10);
  for (int i = 0; i < 10; ++i) progress.tick();
  EXPECT_EQ(progress.done(), 10);
  progress.finish();
  set_log_level(LogLevel::kInfo);
}

TEST(DeriveSeed, StablePerTagAndDistinctAcrossTags) {
  EXPECT_EQ(derive_seed(1, "collect/robot"), derive_seed(1, "collect/robot"));
  EXPECT_NE(derive_seed(1, "collect/robot"), derive_seed(1, "collect/human"));
  EXPECT_NE(derive_seed(1, "collect/robot"), derive_seed(2, "collect/robot"));
}

TEST(ResolveWorkers, PositiveRequestsStandAndZeroMeansEveryCore) {
  EXPECT_EQ(resolve_workers(3), 3);
  EXPECT_GE(resolve_workers(0), 1);
  EXPECT_EQ(resolve_workers(0), resolve_workers(-1));
}

}  // namespace
}  // namespace egowam
