// The runtime settings that need LibTorch (library egowam_core_torch; declared torch-free in
// core/runtime.h so plain translation units can call them).
#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <cmath>
#include <mutex>

#include "egowam/core/allocator.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"

namespace egowam {

bool multithreaded_conv_gradients_ok() {
  static std::once_flag once;
  static bool ok = true;
  std::call_once(once, [] {
    if (!at::hasMKLDNN() || !at::globalContext().userEnabledMkldnn()) return;
    c10::InferenceMode not_inference(false);
    torch::AutoGradMode grad(true);
    auto generator = at::detail::createCPUGenerator(20261224);  // the global generator is left as it is
    const auto first = torch::randn({8, 3, 7, 7}, generator, torch::kFloat).requires_grad_();
    const auto second = torch::randn({8, 8, 3, 3}, generator, torch::kFloat).requires_grad_();
    const auto image = torch::randn({2, 3, 48, 64}, generator, torch::kFloat);
    // A vision stem's start, as model/vision_stem.cpp has it.
    auto gradient = [&](int threads) {
      at::set_num_threads(threads);
      auto y = torch::max_pool2d(torch::relu(torch::conv2d(image, first, {}, 2, 3)), 3, 2, 1);
      y = torch::conv2d(y, second, {}, 1, 1);
      return torch::autograd::grad({y.pow(2).sum()}, {first})[0];
    };
    const int saved = at::get_num_threads();
    const auto one = gradient(1), two = gradient(2);
    at::set_num_threads(saved);
    const double diff = (two - one).abs().max().item<double>(), scale = one.abs().max().item<double>();
    ok = std::isfinite(diff) && diff <= 1e-4 * scale;
  });
  return ok;
}

void guard_convolution_gradients() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (multithreaded_conv_gradients_ok()) return;
    at::globalContext().setUserEnabledMkldnn(false);
    log_warn("this LibTorch (", TORCH_VERSION, ") gets convolution weight gradients wrong on more than one thread "
             "through oneDNN (seen with Debian trixie's 2.6): convolutions run on LibTorch's own kernels instead, "
             "slower (core/runtime.h)");
  });
}

int configure_runtime(int threads) {
  tune_allocator();
  at::set_num_threads(resolve_workers(threads));
  return at::get_num_threads();
}

int runtime_threads() { return at::get_num_threads(); }

void seed_torch(uint64_t seed) { torch::manual_seed(seed); }

}  // namespace egowam
