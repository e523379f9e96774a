#include "egowam/core/device.h"

#include <ATen/Context.h>
#include <torch/cuda.h>

#include <cstdlib>

#include "egowam/core/error.h"

namespace egowam {

torch::Device parse_device(const std::string& spec, const std::string& what, int default_index) {
  if (spec == "cpu") return torch::Device(torch::kCPU);
  int index = default_index;
  if (spec.rfind("cuda:", 0) == 0) {
    const std::string digits = spec.substr(5);
    char* end = nullptr;
    const long v = std::strtol(digits.c_str(), &end, 10);
    check(!digits.empty() && *end == '\0' && v >= 0 && v < 1024, what, " = '", spec,
          "': not a device (cpu | cuda | cuda:N)");
    index = static_cast<int>(v);
  } else {
    check(spec == "cuda", what, " = '", spec, "': not a device (cpu | cuda | cuda:N)");
  }
  check(torch::cuda::is_available(), what, " = '", spec, "', but this LibTorch has no CUDA device (CPU build, or no GPU visible)");
  const int count = static_cast<int>(torch::cuda::device_count());
  check(index < count, what, " = '", spec, "': device ", index, " of ", count, " CUDA device(s)");
  return torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(index));
}

void allow_tf32(bool on) {
  at::globalContext().setAllowTF32CuBLAS(on);
  at::globalContext().setAllowTF32CuDNN(on);
}

}  // namespace egowam
