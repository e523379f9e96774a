// libFuzzer harness over the npy and npz readers (maintenance target, outside CI; see
// tests/io/fuzz/run_fuzz.sh). Any egowam::Error is a clean rejection; crashes, leaks,
// sanitizer reports and other exceptions are bugs.
#include <cstddef>
#include <cstdint>

#include "egowam/core/error.h"
#include "egowam/io/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    egowam::io::NpyArray a = egowam::io::parse_npy(data, size, "fuzz.npy");
    (void)a.to_double();
  } catch (const egowam::Error&) {
  }
  try {
    auto arrays = egowam::io::parse_npz(data, size, "fuzz.npz");
    for (auto& [name, a] : arrays) (void)a.numel();
  } catch (const egowam::Error&) {
  }
  return 0;
}
