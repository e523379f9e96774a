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
/// Throws naming the value for a count below 0 or above kMaxThreadsPerCore x the cores.
int configure_runtime(int threads);
inline constexpr int kMaxThreadsPerCore = 8;
/// "" where this LibTorch's oneDNN convolution gradients match its own kernels' on one and on
/// two threads, on a vision stem's start (a 7x7 stride-2 convolution of 3 channels, ReLU,
/// max-pool, a 3x3 convolution of 8 channels); else which thread counts are wrong and by how
/// much. Debian trixie's LibTorch 2.6 (system oneDNN 3.6) gets the input gradient of 3x3
/// stride-1 convolutions of 4 or 8 channels wrong on one thread every time, and on two threads
/// now and then (bench/RESULTS.md, session 22); 1.13 and forky's 2.14 get them right. Measured
/// once per process (a few ms) on a generator of its own; "" where oneDNN is not in use.
std::string onednn_conv_gradient_fault();
/// Once per process: where onednn_conv_gradient_fault() finds a fault, turns oneDNN off for
/// LibTorch's operators (setUserEnabledMkldnn(false): convolutions on LibTorch's own kernels,
/// right and slower) and warns once. Process-wide, since a step's thread count is not fixed: a
/// sharded step, a data-parallel rank or `--threads 1` runs its convolutions on one thread.
/// What trains convolutions calls it first (the trainer, the VAE and DINO pretraining, bench
/// model), and Policy::load once its checks pass, so that a policy's chunks are the same bits in
/// a server and in the process that trained it.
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
