#pragma once
// Per-op CPU profile of a piece of LibTorch work: self time by operator name, from LibTorch's
// legacy autograd profiler (the API shared by 1.13 and 2.x). Torch-free header.
#include <functional>
#include <string>
#include <vector>

namespace egowam::model {

struct OpTime {
  std::string name;   // ATen operator, e.g. aten::native_group_norm_backward
  double self_ms = 0; // time inside this op and not inside a nested recorded op, summed over calls
  double total_ms = 0;
  long calls = 0;
};

struct OpProfile {
  std::vector<OpTime> ops;  // by self time, largest first
  double wall_ms = 0;       // wall time of the profiled calls, summed
  int reps = 0;
};

/// Runs `work` `reps` times under the profiler (after one unprofiled warm-up call).
/// With `by_shape`, ops are told apart by their input shapes too ("aten::mm [100,256] [256,1024]").
OpProfile profile_ops(const std::function<void()>& work, int reps, bool by_shape = false);

/// The `top` largest ops as a Markdown table, times per call of `work`.
std::string format_op_profile(const OpProfile& profile, const std::string& title, int top);

}  // namespace egowam::model
