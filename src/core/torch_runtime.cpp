// The runtime settings that need LibTorch (library egowam_core_torch; declared torch-free in
// core/runtime.h so plain translation units can call them).
#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <vector>

#include "egowam/core/allocator.h"
#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"

namespace egowam {

// Whether oneDNN's convolution gradients match LibTorch's own kernels on one and on two threads.
std::string onednn_conv_gradient_fault() {
  static std::once_flag once;
  static std::string fault;
  std::call_once(once, [] {
    if (!at::hasMKLDNN() || !at::globalContext().userEnabledMkldnn()) return;
    c10::InferenceMode not_inference(false);
    torch::AutoGradMode grad(true);
    auto generator = at::detail::createCPUGenerator(20261224);  // the global generator is left as it is
    const auto first = torch::randn({8, 3, 7, 7}, generator, torch::kFloat).requires_grad_();
    const auto second = torch::randn({8, 8, 3, 3}, generator, torch::kFloat).requires_grad_();
    const auto image = torch::randn({2, 3, 48, 64}, generator, torch::kFloat);
    // A vision stem's start, as model/vision_stem.cpp has it. The first weight's gradient goes
    // through the second convolution's input gradient, which trixie's 2.6 gets wrong on one thread.
    auto gradients = [&](bool onednn, int threads) {
      at::globalContext().setUserEnabledMkldnn(onednn);
      at::set_num_threads(threads);
      auto y = torch::max_pool2d(torch::relu(torch::conv2d(image, first, {}, 2, 3)), 3, 2, 1);
      y = torch::conv2d(y, second, {}, 1, 1);
      return torch::autograd::grad({y.pow(2).sum()}, {first, second});
    };
    const int saved = at::get_num_threads();
    const auto reference = gradients(false, 1);  // LibTorch's own kernels
    std::vector<std::string> wrong;
    for (int threads : {1, 2}) {
      const auto got = gradients(true, threads);
      double worst = 0;
      for (size_t i = 0; i < got.size(); ++i) {
        const double diff = (got[i] - reference[i]).abs().max().item<double>();
        const double rel = diff / reference[i].abs().max().item<double>();
        worst = std::isfinite(rel) ? std::max(worst, rel) : INFINITY;
      }
      if (worst <= 1e-4) continue;
      char text[96];
      if (std::isfinite(worst))
        std::snprintf(text, sizeof(text), "on %d thread%s (relative error %.2g)", threads, threads > 1 ? "s" : "", worst);
      else
        std::snprintf(text, sizeof(text), "on %d thread%s (non-finite values)", threads, threads > 1 ? "s" : "");
      wrong.emplace_back(text);
    }
    at::set_num_threads(saved);
    at::globalContext().setUserEnabledMkldnn(true);
    for (size_t i = 0; i < wrong.size(); ++i) fault += (i ? " and " : "") + wrong[i];
  });
  return fault;
}

void guard_convolution_gradients() {
  static std::once_flag once;
  std::call_once(once, [] {
    const auto fault = onednn_conv_gradient_fault();
    if (fault.empty()) return;
    at::globalContext().setUserEnabledMkldnn(false);
    log_warn("this LibTorch (", TORCH_VERSION, ") gets convolution gradients wrong through oneDNN ", fault,
             " (seen with Debian trixie's 2.6: input gradients of 3x3 convolutions of 8 channels or fewer, on one "
             "thread every time, on two now and then): convolutions run on LibTorch's own kernels instead, "
             "slower (core/runtime.h)");
  });
}

int configure_runtime(int threads) {
  // Thousands of OpenMP threads on a few cores run for minutes before the first op (issue 46:
  // --threads 4096 took minutes, 100000 never finished): a bound well above any useful count.
  const int cores = resolve_workers(0), most = kMaxThreadsPerCore * cores;
  check(threads >= 0 && threads <= most, "--threads = ", threads, " must be in [0, ", most, "] (0: all cores; at most ",
        kMaxThreadsPerCore, " x the ", cores, " cores of this machine)");
  tune_allocator();
  at::set_num_threads(resolve_workers(threads));
  return at::get_num_threads();
}

int runtime_threads() { return at::get_num_threads(); }

void seed_torch(uint64_t seed) { torch::manual_seed(seed); }

}  // namespace egowam
