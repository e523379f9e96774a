// libFuzzer harness over the safetensors reader (raw level and torch loading); see run_fuzz.sh.
#include <cstddef>
#include <cstdint>

#include "egowam/core/error.h"
#include "egowam/io/safetensors.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    auto tensors = egowam::io::load_safetensors_bytes(data, size, "fuzz.safetensors");
    for (auto& [name, t] : tensors) (void)t.numel();
  } catch (const egowam::Error&) {
  }
  return 0;
}
