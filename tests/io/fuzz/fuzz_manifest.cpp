// libFuzzer harness over the dataset manifest reader (io/dataset.h); see run_fuzz.sh.
//
// Dataset::open takes a folder (there is no entry point for manifest text), so each execution
// writes the input as <tmp>/manifest.json ($FUZZ_TMPDIR, default /dev/shm) of
// a folder prepared once: episodes/ep_000000.h5 and ep_000001.h5 exist there (copies of real
// episodes when FUZZ_MANIFEST_EPISODES names a dataset folder, else empty files), so entries
// naming them get past the existence check. A manifest that opens is then queried (episodes
// per embodiment and split, totals, description) and opened twice as a merged list.
//
// Expected outcomes: success, or an egowam::Error naming the manifest. A finding: a crash,
// a sanitizer report, a leak, a timeout, or any other exception escaping Dataset::open (a
// raw nlohmann::json or std:: exception), on which the harness aborts.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <typeinfo>

#include "egowam/core/error.h"
#include "fuzz_common.h"
#include "egowam/core/log.h"
#include "egowam/io/dataset.h"

namespace {
using fuzz::finding;
using fuzz::guarded;
using fuzz::scratch_dir;
std::string g_dir;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  egowam::set_log_level(egowam::LogLevel::kError);
  namespace sfs = std::filesystem;
  g_dir = scratch_dir() + "/fuzz_manifest." + std::to_string(getpid());
  sfs::remove_all(g_dir);
  sfs::create_directories(g_dir + "/episodes");
  const char* source = std::getenv("FUZZ_MANIFEST_EPISODES");
  for (const char* name : {"ep_000000.h5", "ep_000001.h5"}) {
    const std::string to = g_dir + "/episodes/" + name;
    const std::string from = source ? std::string(source) + "/episodes/" + name : "";
    if (!from.empty() && sfs::exists(from))
      sfs::copy_file(from, to, sfs::copy_options::overwrite_existing);
    else
      std::ofstream(to).put('\0');
  }
  std::atexit([] { std::filesystem::remove_all(g_dir); });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  {
    std::ofstream out(g_dir + "/manifest.json", std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  egowam::io::Dataset dataset;
  if (!guarded("open", [&] { dataset = egowam::io::Dataset::open(g_dir); })) return 0;
  guarded("queries", [&] {
    (void)dataset.total_frames();
    (void)dataset.total_hours();
    (void)dataset.description();
    for (const auto& name : dataset.embodiments()) {
      (void)dataset.count_of(name);
      (void)dataset.episodes_of(name);
      (void)dataset.episodes_of(name, "train");
      for (const auto& e : dataset.episodes_of(name, "val")) (void)e.duration_s();
    }
    (void)dataset.episodes_of("no-such-embodiment", "train");
  });
  guarded("episodes_of(missing)", [&] { (void)dataset.episodes_of("no-such-embodiment"); });
  guarded("open(list)", [&] {
    auto both = egowam::io::Dataset::open(std::vector<std::string>{g_dir, g_dir});
    if (both.size() != 2 * dataset.size()) std::abort();
  });
  return 0;
}
