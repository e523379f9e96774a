#include "egowam/pipeline/info.h"

#include <dlfcn.h>
#include <torch/torch.h>

// The EGOWAM_SUBSET=model build (scripts/device-check.sh) compiles this file into its egowam
// without the simulator, HDF5, OpenCV or the distributed trainer.
#ifndef EGOWAM_MODEL_SUBSET
#include <H5public.h>
#include <mujoco/mujoco.h>

#include <opencv2/core/version.hpp>
#endif

#include <filesystem>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/runtime.h"
#include "egowam/model/kernels.h"
#ifndef EGOWAM_MODEL_SUBSET
#include "egowam/sim/renderer.h"
#include "egowam/train/distributed.h"
#endif

namespace egowam::pipeline {
namespace {

// The file that defines `symbol` in this process, links resolved (Debian's libblas.so.3 is an
// alternative: OpenBLAS or reference BLAS, ~15x slower here), or "not loaded".
std::string defining_library(const char* symbol) {
  void* address = dlsym(RTLD_DEFAULT, symbol);
  Dl_info where{};
  if (address == nullptr || dladdr(address, &where) == 0 || where.dli_fname == nullptr) return "not loaded";
  std::error_code error;
  const auto file = std::filesystem::canonical(where.dli_fname, error);
  return error ? where.dli_fname : file.string();
}

}  // namespace

nlohmann::json build_info() {
  nlohmann::json info;
  info["egowam"] = EGOWAM_VERSION;
  info["libtorch"] = TORCH_VERSION;
  info["threads"] = runtime_threads();
  info["blas"] = defining_library("sgemm_");
  const std::string fault = onednn_conv_gradient_fault();
  info["onednn"] = !at::hasMKLDNN()                            ? "not in this LibTorch"
                   : !at::globalContext().userEnabledMkldnn() ? "off"
                   : fault.empty()                            ? "on (convolution gradients match LibTorch's own on 1 and 2 threads)"
                                   : "on, but its convolution gradients are wrong " + fault +
                                         ": training turns it off (core/runtime.h)";
  // The kernel seam's backends (model/kernels.h): which this process can run, and which runs.
  nlohmann::json kernels = nlohmann::json::object();
  for (const auto& b : model::kernel_backends())
    kernels[b.seam].push_back({{"name", b.name}, {"available", b.available}, {"selected", b.selected}, {"what", b.what}});
  info["kernels"] = kernels;
  info["cuda"] = torch::cuda::is_available()
                     ? std::to_string(torch::cuda::device_count()) + " device(s)"
                     : std::string(at::hasCUDA() ? "built with CUDA, no device visible" : "not in this LibTorch");
#ifdef EGOWAM_MODEL_SUBSET
  for (const char* key : {"nccl", "renderer", "mujoco", "hdf5", "opencv"}) info[key] = "not in this build (EGOWAM_SUBSET=model)";
#else
  info["nccl"] = train::nccl_available() ? "linked" : "not linked";
  try {
    info["renderer"] = sim::render_platform();
  } catch (const Error& e) {
    info["renderer"] = e.what();
  }
  info["mujoco"] = mj_versionString();
  unsigned major = 0, minor = 0, release = 0;
  H5get_libversion(&major, &minor, &release);
  info["hdf5"] = std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(release);
  info["opencv"] = CV_VERSION;
#endif
  return info;
}

std::string format_info(const nlohmann::json& info) {
  std::ostringstream out;
  for (const char* key : {"egowam", "libtorch", "threads", "blas", "onednn", "cuda", "nccl", "renderer", "mujoco",
                          "hdf5", "opencv"}) {
    const auto& v = info.at(key);
    out << key << std::string(10 - std::string(key).size(), ' ') << (v.is_string() ? v.get<std::string>() : v.dump())
        << "\n";
  }
  // One line per seam: its backends, the selected one starred, those this process cannot run
  // marked "(not loaded)".
  for (const auto& [seam, backends] : info.at("kernels").items()) {
    out << seam << std::string(seam.size() < 10 ? 10 - seam.size() : 1, ' ');
    bool first = true;
    for (const auto& b : backends) {
      out << (first ? "" : ", ") << b.at("name").get<std::string>() << (b.at("selected").get<bool>() ? "*" : "")
          << (b.at("available").get<bool>() ? "" : " (not loaded)");
      first = false;
    }
    out << "\n";
  }
  return out.str();
}

}  // namespace egowam::pipeline
