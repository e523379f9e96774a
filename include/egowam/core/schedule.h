#pragma once
// Learning-rate schedule: linear warm-up from 0 to the base rate, then cosine decay to
// min_lr_ratio * base at the last step.
#include <cstdint>

namespace egowam {

struct ScheduleOptions {
  double lr = 3e-4;            ///< base learning rate
  int64_t warmup_steps = 100;  ///< linear ramp length
  int64_t total_steps = 1000;  ///< step count of the whole run
  double min_lr_ratio = 0.1;   ///< floor of the cosine as a fraction of lr
};

/// Learning rate for 0-based `step`.
double learning_rate(const ScheduleOptions& options, int64_t step);

}  // namespace egowam
