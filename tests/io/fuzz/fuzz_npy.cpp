// libFuzzer harness over the npy and npz readers (maintenance target, outside CI; see
// tests/io/fuzz/run_fuzz.sh). Any egowam::Error is a clean rejection; crashes, leaks,
// sanitizer reports and other exceptions are bugs. An archive that parses is written again
// (stored or deflated) and must read back the same, without an Error.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "egowam/core/error.h"
#include "egowam/io/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    egowam::io::NpyArray a = egowam::io::parse_npy(data, size, "fuzz.npy");
    (void)a.to_double();
  } catch (const egowam::Error&) {
  }
  std::map<std::string, egowam::io::NpyArray> arrays;
  try {
    arrays = egowam::io::parse_npz(data, size, "fuzz.npz");
  } catch (const egowam::Error&) {
    return 0;
  }
  // Outside the try: an Error here (or a mismatch) is a bug, reported as a crash.
  std::vector<uint8_t> again = egowam::io::serialize_npz(arrays, size % 2 == 1);
  auto back = egowam::io::parse_npz(again.data(), again.size(), "again.npz");
  if (back.size() != arrays.size()) std::abort();
  for (auto& [name, a] : arrays) {
    auto it = back.find(name);
    if (it == back.end() || it->second.dtype != a.dtype || it->second.shape != a.shape || it->second.data != a.data)
      std::abort();
  }
  return 0;
}
