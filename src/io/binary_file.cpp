// Whole-file binary I/O shared by the npy, npz and safetensors code (declared in npy.h).
#include "egowam/io/npy.h"

#include <fstream>
#include <string>
#include <vector>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"

namespace egowam::io {

std::vector<uint8_t> read_binary_file(const std::string& path) {
  std::ifstream file(path, std::ios::binary | std::ios::ate);
  if (!file) fail(path, ": cannot open (", fs::exists(path) ? "not readable" : "no such file", ")");
  std::streamsize n = file.tellg();
  if (n < 0) fail(path, ": cannot determine size");
  std::vector<uint8_t> bytes(static_cast<size_t>(n));
  file.seekg(0);
  if (n > 0 && !file.read(reinterpret_cast<char*>(bytes.data()), n)) fail(path, ": read failed");
  return bytes;
}

void write_binary_file_atomic(const std::string& path, const std::vector<uint8_t>& bytes) {
  fs::AtomicPath out(path);
  {
    std::ofstream file(out.tmp(), std::ios::binary);
    if (!file) fail(path, ": cannot open for writing");
    file.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    file.flush();
    if (!file) fail(path, ": write failed");
  }
  out.commit();
}

}  // namespace egowam::io
