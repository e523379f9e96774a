#pragma once
// Where tensors live: "cpu", "cuda" (device 0, or the local rank's) or "cuda:N". Library
// egowam_core_torch. A spec that is not one of these, or a CUDA device this LibTorch or this
// machine does not have, is a one-line error naming `what` (e.g. "train.device", "--device").
#include <torch/types.h>

#include <string>

namespace egowam {

/// `default_index` is the device of a bare "cuda" (a data-parallel rank passes its local rank).
torch::Device parse_device(const std::string& spec, const std::string& what, int default_index = 0);

/// Lets CUDA's fp32 matmuls (cuBLAS) and convolutions (cuDNN) run in TF32, or not; process-wide.
/// No effect on the CPU.
void allow_tf32(bool on);

}  // namespace egowam
