#pragma once
// The device the `cuda` tests run on: cuda:0 where this LibTorch sees a GPU; the CPU where
// EGOWAM_TEST_DEVICE=cpu asks for it (scripts/device-check.sh --local: the same comparisons CPU
// against CPU, which checks the tests themselves where no GPU is); else none, and they skip.
#include <torch/cuda.h>
#include <torch/torch.h>

#include <cstdlib>
#include <optional>
#include <string>

namespace egowam::model::testing {

inline std::optional<torch::Device> device_under_test() {
  if (torch::cuda::is_available()) return torch::Device(torch::kCUDA, 0);
  const char* env = std::getenv("EGOWAM_TEST_DEVICE");
  if (env != nullptr && std::string(env) == "cpu") return torch::Device(torch::kCPU);
  return std::nullopt;
}

inline constexpr const char* kNoDeviceUnderTest =
    "this LibTorch has no CUDA device (EGOWAM_TEST_DEVICE=cpu runs these on the CPU)";

}  // namespace egowam::model::testing
