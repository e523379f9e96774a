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
