#pragma once
// bf16 autocast (train.precision, bench model --precision) across LibTorch versions: 1.13 has a
// call per device (set_enabled for CUDA, set_cpu_enabled, ...); 2.4 replaced them with
// set_autocast_enabled(device type, on) and deprecated the old ones. Autocast is thread-local.
#include <ATen/autocast_mode.h>
#include <torch/version.h>

namespace egowam::model {

#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 4)
inline bool autocast_enabled(c10::DeviceType type) { return at::autocast::is_autocast_enabled(type); }
inline void set_autocast(c10::DeviceType type, bool on) {
  if (on) at::autocast::set_autocast_dtype(type, at::kBFloat16);
  at::autocast::set_autocast_enabled(type, on);
}
#else
inline bool autocast_enabled(c10::DeviceType type) {
  return type == c10::DeviceType::CPU ? at::autocast::is_cpu_enabled() : at::autocast::is_enabled();
}
inline void set_autocast(c10::DeviceType type, bool on) {
  if (type == c10::DeviceType::CPU) {
    if (on) at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
    at::autocast::set_cpu_enabled(on);
  } else {
    if (on) at::autocast::set_autocast_gpu_dtype(at::kBFloat16);
    at::autocast::set_enabled(on);
  }
}
#endif

/// Whether autocast is on for the CPU or CUDA on this thread.
inline bool any_autocast() { return autocast_enabled(c10::DeviceType::CPU) || autocast_enabled(c10::DeviceType::CUDA); }

/// bf16 autocast on `device`'s type for one scope on this thread: matmuls and convolutions in
/// bf16, weights (and so gradients and optimiser state) in fp32. Off again, and the cast cache
/// cleared, however the scope ends; `on` false makes it a no-op.
class Bf16Autocast {
 public:
  Bf16Autocast(const c10::Device& device, bool on = true) : type_(device.type()), on_(on) {
    if (on_) set_autocast(type_, true);
  }
  ~Bf16Autocast() {
    if (!on_) return;
    set_autocast(type_, false);
    at::autocast::clear_cache();
  }
  Bf16Autocast(const Bf16Autocast&) = delete;
  Bf16Autocast& operator=(const Bf16Autocast&) = delete;

 private:
  c10::DeviceType type_;
  bool on_;
};

}  // namespace egowam::model
