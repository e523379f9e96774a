#include "egowam/core/device.h"

#include <ATen/Context.h>
#include <torch/cuda.h>

#include <cstdlib>

#include "egowam/core/error.h"

namespace egowam {

int cuda_device_index(const std::string& spec, const std::string& what, int local_rank, int count, bool bound) {
  if (spec.rfind("cuda:", 0) == 0) {
    const std::string digits = spec.substr(5);
    char* end = nullptr;
    const long v = std::strtol(digits.c_str(), &end, 10);
    check(!digits.empty() && *end == '\0' && v >= 0 && v < 1024, what, " = '", spec,
          "': not a device (cpu | cuda | cuda:N)");
    check(v < count, what, " = '", spec, "': device ", v, " of ", count, " CUDA device(s)");
    return static_cast<int>(v);
  }
  check(spec == "cuda", what, " = '", spec, "': not a device (cpu | cuda | cuda:N)");
  if (count == 1 && bound) return 0;  // the one GPU a launcher (or the user) gave this rank
  check(local_rank < count, what, " = 'cuda': local rank ", local_rank, " has no GPU of its own: this process sees ",
        count, " CUDA device(s); start at most ", count,
        " ranks on this node, or give each rank one GPU (CUDA_VISIBLE_DEVICES)");
  return local_rank;
}

torch::Device parse_device(const std::string& spec, const std::string& what, int local_rank) {
  if (spec == "cpu") return torch::Device(torch::kCPU);
  cuda_device_index(spec, what, 0, 1024, false);  // the spec's own errors first, on any machine
  check(torch::cuda::is_available(), what, " = '", spec, "', but this LibTorch has no CUDA device (CPU build, or no GPU visible)");
  const char* visible = std::getenv("CUDA_VISIBLE_DEVICES");
  const int index = cuda_device_index(spec, what, local_rank, static_cast<int>(torch::cuda::device_count()),
                                      visible != nullptr && *visible != '\0');
  return torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(index));
}

void allow_tf32(bool on) {
  at::globalContext().setAllowTF32CuBLAS(on);
  at::globalContext().setAllowTF32CuDNN(on);
}

}  // namespace egowam
