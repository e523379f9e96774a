#pragma once
// Process-wide runtime settings: intra-op threads and seeding. Declared without torch so
// plain translation units can call them; configure_runtime, runtime_threads and seed_torch
// live in library egowam_core_torch (src/core/torch_runtime.cpp), the rest in egowam_core.
#include <cstdint>
#include <functional>
#include <string_view>

namespace egowam {

/// Tunes the heap (core/allocator.h, once) and sets LibTorch's intra-op thread count (0: all
/// cores; LibTorch 1.13 starts with one here), which sets the OpenMP pool that Debian's OpenBLAS
/// (openmp build) also uses. Returns the count.
int configure_runtime(int threads);
/// Whether this LibTorch's convolution weight gradient on two threads matches the one on one
/// thread, on a vision stem's start (a 7x7 stride-2 convolution of 3 channels, ReLU, max-pool, a
/// 3x3 convolution). Debian trixie's LibTorch 2.6 (system oneDNN 3.6) gets it wrong, up to NaN,
/// on two threads; 1.13 gets it right. Measured once per process (a few ms) on a generator of
/// its own; true where oneDNN is not in use.
bool multithreaded_conv_gradients_ok();
/// Once per process: where multithreaded_conv_gradients_ok() is false, turns oneDNN off for
/// LibTorch's operators (setUserEnabledMkldnn(false): convolutions on LibTorch's own kernels,
/// right and slower) and warns once. What trains convolutions calls it first (the trainer, the
/// VAE and DINO pretraining, bench model), and Policy::load once its checks pass, so that a
/// policy's chunks are the same bits in a server and in the process that trained it.
void guard_convolution_gradients();
/// `requested` when positive, else the machine's core count (at least 1): thread and worker counts.
int resolve_workers(int requested);
/// Runs fn(i) for i in [0, count) on `workers` threads (resolve_workers; at most `count`),
/// each taking the next index. The first exception stops the others from starting new items
/// and is rethrown here once all have finished.
void parallel_for(size_t count, int workers, const std::function<void(size_t)>& fn);
/// LibTorch's current intra-op thread count.
int runtime_threads();

/// Seeds torch's global generator.
void seed_torch(uint64_t seed);

/// A seed derived from a base seed and a tag ("collect/robot", "train/loader"), stable
/// across runs and platforms (splitmix64 over an FNV-1a hash of the tag).
uint64_t derive_seed(uint64_t base, std::string_view tag);

}  // namespace egowam
