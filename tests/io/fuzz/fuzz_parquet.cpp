// libFuzzer harness over the Parquet reader (io/parquet.h); see run_fuzz.sh.
//
// Input: the bytes of a Parquet file, written to <tmp>/f.parquet. Each execution opens it and
// reads every leaf column, then each typed view that fits the column's type. Expected outcomes:
// success or an egowam::Error naming the file. A finding: a crash, a sanitizer report, a leak,
// an allocation past libFuzzer's limit, or another exception type.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "egowam/io/parquet.h"
#include "fuzz_common.h"

namespace {
std::string g_path;
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  g_path = fuzz::scratch_dir() + "/fuzz_parquet." + std::to_string(getpid()) + ".parquet";
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  {
    std::ofstream out(g_path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  using namespace egowam::io::parquet;
  fuzz::guarded("parquet", [&] {
    const File f = File::open(g_path);
    for (const auto& c : f.columns()) {
      const std::string name = c.path.size() == 1 || c.list ? c.name : c.dotted();
      fuzz::guarded("parquet", [&] { (void)f.read(name); });
      fuzz::guarded("parquet", [&] {
        if (c.list) {
          std::vector<float> m;
          (void)f.float_matrix(name, m);
        } else if (c.type == Physical::kByteArray || c.type == Physical::kFixedLenByteArray) {
          (void)f.strings(name);
        } else {
          (void)f.doubles(name);
          if (c.type != Physical::kFloat && c.type != Physical::kDouble) (void)f.int64s(name);
        }
      });
    }
  });
  return 0;
}
