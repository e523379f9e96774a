#pragma once
// Heap settings for LibTorch on glibc. By default glibc serves blocks above a dynamic threshold
// (128 KiB .. 32 MiB) with mmap and trims freed memory back to the OS, so a training step that
// frees and re-creates the same activation tensors every step page-faults them in again (measured
// on sim-small: 881k -> 192k minor faults and 0.19 -> 0.13 s per step with the settings below).
#include <string>

namespace egowam {

/// Raises glibc's mmap threshold to 32 MiB and its trim threshold to 2 GiB (freed memory stays
/// in the process for reuse). Skipped, per setting, where the user set MALLOC_MMAP_THRESHOLD_ or
/// MALLOC_TRIM_THRESHOLD_ in the environment, and everywhere when EGOWAM_MALLOC=default. Returns
/// a one-line description of what was applied (for the debug log). Runs once per process; later
/// calls return the first call's description. The CLI calls it first thing; configure_runtime and
/// Policy::load call it too, for programs that use the library directly (a stand-alone program
/// timed the paper preset's inference at 150 ms without it and 117 ms with it, session 16).
std::string tune_allocator();

}  // namespace egowam
