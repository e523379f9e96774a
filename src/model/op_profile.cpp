#include "egowam/model/op_profile.h"

#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <iomanip>
#include <map>
#include <sstream>

namespace egowam::model {

OpProfile profile_ops(const std::function<void()>& work, int reps, bool by_shape) {
  namespace prof = torch::autograd::profiler;
  work();  // warm-up: first calls allocate and pick kernels
  OpProfile out;
  out.reps = reps;
  prof::enableProfilerLegacy(torch::profiler::impl::ProfilerConfig(torch::profiler::impl::ProfilerState::CPU, by_shape));
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < reps; ++i) work();
  out.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  const auto lists = prof::disableProfilerLegacy();

  std::map<std::string, OpTime> by_name;
  for (const auto& events : lists) {
    // Push/pop ranges nest per thread: a frame's self time is its span minus its children's spans.
    struct Frame {
      const prof::LegacyEvent* push;
      double child_us;
    };
    std::vector<Frame> stack;
    for (const auto& e : events) {
      if (e.kind() == prof::EventKind::PushRange) {
        stack.push_back({&e, 0.0});
      } else if (e.kind() == prof::EventKind::PopRange && !stack.empty()) {
        const Frame frame = stack.back();
        stack.pop_back();
        const double span = frame.push->cpuElapsedUs(e);
        std::string name = frame.push->name();
        if (by_shape) {
          for (const auto& shape : frame.push->shapes()) {
            name += " [";
            for (size_t i = 0; i < shape.size(); ++i) name += (i ? "," : "") + std::to_string(shape[i]);
            name += "]";
          }
        }
        auto& op = by_name[name];
        op.name = name;
        op.total_ms += span / 1e3;
        op.self_ms += (span - frame.child_us) / 1e3;
        ++op.calls;
        if (!stack.empty()) stack.back().child_us += span;
      }
    }
  }
  for (auto& [name, op] : by_name) out.ops.push_back(op);
  std::sort(out.ops.begin(), out.ops.end(), [](const OpTime& a, const OpTime& b) { return a.self_ms > b.self_ms; });
  return out;
}

std::string format_op_profile(const OpProfile& p, const std::string& title, int top) {
  std::ostringstream s;
  const double reps = std::max(1, p.reps);
  double self_sum = 0;
  for (const auto& op : p.ops) self_sum += op.self_ms;
  s << std::fixed << std::setprecision(2);
  s << title << ": " << p.reps << " calls, " << p.wall_ms / reps << " ms wall per call (profiled), "
    << self_sum / reps << " ms recorded self time per call\n";
  s << "| op | self ms/call | share | calls/call |\n|---|---|---|---|\n";
  for (size_t i = 0; i < p.ops.size() && static_cast<int>(i) < top; ++i) {
    const auto& op = p.ops[i];
    s << "| " << op.name << " | " << op.self_ms / reps << " | " << std::setprecision(1)
      << 100.0 * op.self_ms / std::max(self_sum, 1e-9) << " % | " << static_cast<double>(op.calls) / reps
      << " |\n" << std::setprecision(2);
  }
  return s.str();
}

}  // namespace egowam::model
