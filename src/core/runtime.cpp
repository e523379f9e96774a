#include "egowam/core/runtime.h"

#include <algorithm>
#include <thread>

namespace egowam {

int resolve_workers(int requested) {
  return requested > 0 ? requested : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

uint64_t derive_seed(uint64_t base, std::string_view tag) {
  uint64_t hash = 1469598103934665603ull;
  for (char c : tag) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 1099511628211ull;
  }
  uint64_t z = base + hash + 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

}  // namespace egowam
