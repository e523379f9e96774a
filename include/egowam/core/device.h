#pragma once
// Where tensors live: "cpu", "cuda" (device 0, or the local rank's) or "cuda:N". Library
// egowam_core_torch. A spec that is not one of these, or a CUDA device this LibTorch or this
// machine does not have, is a one-line error naming `what` (e.g. "train.device", "--device").
#include <torch/types.h>

#include <string>

namespace egowam {

/// A data-parallel rank passes its local rank: a bare "cuda" is then that rank's GPU (below).
torch::Device parse_device(const std::string& spec, const std::string& what, int local_rank = 0);

/// The CUDA device `spec` ("cuda" or "cuda:N") names for local rank `local_rank` on a machine
/// that shows this process `count` CUDA devices: cuda:N is N; a bare "cuda" is the local rank's
/// GPU, or device 0 where the process sees one GPU only and `bound` (CUDA_VISIBLE_DEVICES is set:
/// a launcher gave each rank its own, as `srun --gpus-per-task=1` does). More local ranks than
/// GPUs, or an N past the last device, is a one-line error naming `what`.
int cuda_device_index(const std::string& spec, const std::string& what, int local_rank, int count, bool bound);

/// Lets CUDA's fp32 matmuls (cuBLAS) and convolutions (cuDNN) run in TF32, or not; process-wide.
/// No effect on the CPU.
void allow_tf32(bool on);

}  // namespace egowam
