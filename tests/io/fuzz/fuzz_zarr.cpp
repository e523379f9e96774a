// libFuzzer harness over the Zarr v3 array reader (io/zarr.h); see run_fuzz.sh.
//
// Input: an array's zarr.json text, then a line `%%`, then the bytes of its chunk (or shard)
// file, written to <tmp>/a/zarr.json and to the chunk key of grid position 0 (`c/0`, `c/0/0`,
// ... by the rank of the parsed shape; `c/0` when the JSON does not parse). Each execution
// opens the array and reads it (read_double, read_int64 or read_bytes by data type).
// Expected outcomes: success or an egowam::Error naming the file. A finding: a crash, a
// sanitizer report, a leak, an allocation past libFuzzer's limit, or another exception type.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "egowam/io/zarr.h"
#include "fuzz_common.h"

namespace {
std::string g_dir;

void write_file(const std::string& path, const char* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(data, static_cast<std::streamsize>(size));
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  g_dir = fuzz::scratch_dir() + "/fuzz_zarr." + std::to_string(getpid());
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const size_t split = input.find("\n%%\n");
  const std::string meta = input.substr(0, split);
  const std::string chunk = split == std::string::npos ? std::string() : input.substr(split + 4);
  std::filesystem::remove_all(g_dir);
  const std::string dir = g_dir + "/a";
  std::filesystem::create_directories(dir);
  write_file(dir + "/zarr.json", meta.data(), meta.size());
  size_t rank = 1;
  try {
    const auto j = nlohmann::json::parse(meta);
    if (j.is_object() && j.contains("shape") && j["shape"].is_array()) rank = std::max<size_t>(1, j["shape"].size());
  } catch (const std::exception&) {
  }
  std::string path = dir + "/c";
  for (size_t d = 0; d + 1 < std::min<size_t>(rank, 8); ++d) path += "/0";
  std::filesystem::create_directories(path);
  write_file(path + "/0", chunk.data(), chunk.size());
  fuzz::guarded("zarr", [&] {
    const egowam::io::zarr::Array a = egowam::io::zarr::Array::open(dir);
    switch (a.dtype().kind) {
      case egowam::io::zarr::Kind::kBytes:
        (void)a.read_bytes();
        break;
      case egowam::io::zarr::Kind::kFloat:
        (void)a.read_double();
        break;
      default:
        (void)a.read_int64();
        (void)a.read_double();
    }
  });
  return 0;
}
