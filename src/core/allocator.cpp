#include "egowam/core/allocator.h"

#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace egowam {

namespace {

std::string apply() {
#if defined(__GLIBC__)
  const char* mode = std::getenv("EGOWAM_MALLOC");
  if (mode && std::strcmp(mode, "default") == 0) return "allocator: glibc defaults (EGOWAM_MALLOC=default)";
  std::string applied;
  auto set = [&](int param, int value, const char* env, const char* what) {
    if (std::getenv(env)) {
      applied += std::string(applied.empty() ? "" : ", ") + what + " from " + env;
      return;
    }
    if (mallopt(param, value) == 1) applied += std::string(applied.empty() ? "" : ", ") + what + " " + std::to_string(value);
  };
  set(M_MMAP_THRESHOLD, 32 << 20, "MALLOC_MMAP_THRESHOLD_", "mmap threshold");
  // mallopt takes an int: 2^31 - 1 bytes is the largest trim threshold it can express.
  set(M_TRIM_THRESHOLD, 0x7fffffff, "MALLOC_TRIM_THRESHOLD_", "trim threshold");
  return "allocator: " + applied;
#else
  return "allocator: platform defaults (not glibc)";
#endif
}

}  // namespace

std::string tune_allocator() {
  static const std::string applied = apply();
  return applied;
}

}  // namespace egowam
