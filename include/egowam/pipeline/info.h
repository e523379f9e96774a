#pragma once
// What this build and machine run on, for bug reports and before long runs: egowam's and its
// libraries' versions, the threads, the BLAS and oneDNN LibTorch calls, CUDA and NCCL, and the
// GL renderer the simulator draws with. `egowam info` prints it (`--json` as JSON).
#include <nlohmann/json.hpp>

#include <string>

namespace egowam::pipeline {

/// Keys: egowam, libtorch, threads, blas, onednn, cuda, nccl, renderer, mujoco, hdf5, opencv.
/// A part that cannot be asked (no GL library, say) holds its one-line error instead of a value.
nlohmann::json build_info();

/// build_info() as aligned "key  value" lines.
std::string format_info(const nlohmann::json& info);

}  // namespace egowam::pipeline
