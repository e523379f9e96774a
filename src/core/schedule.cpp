#include "egowam/core/schedule.h"

#include <algorithm>
#include <cmath>

namespace egowam {

double learning_rate(const ScheduleOptions& o, int64_t step) {
  if (o.warmup_steps > 0 && step < o.warmup_steps) return o.lr * double(step + 1) / double(o.warmup_steps);
  int64_t decay_steps = std::max<int64_t>(1, o.total_steps - o.warmup_steps - 1);
  double progress = std::clamp(double(step - o.warmup_steps) / double(decay_steps), 0.0, 1.0);
  double cosine = 0.5 * (1.0 + std::cos(M_PI * progress));
  return o.lr * (o.min_lr_ratio + (1.0 - o.min_lr_ratio) * cosine);
}

}  // namespace egowam
