// The runtime settings that need LibTorch (library egowam_core_torch; declared torch-free in
// core/runtime.h so plain translation units can call them).
#include <torch/torch.h>

#include "egowam/core/allocator.h"
#include "egowam/core/runtime.h"

namespace egowam {

int configure_runtime(int threads) {
  tune_allocator();
  at::set_num_threads(resolve_workers(threads));
  return at::get_num_threads();
}

int runtime_threads() { return at::get_num_threads(); }

void seed_torch(uint64_t seed) { torch::manual_seed(seed); }

}  // namespace egowam
