#include "egowam/data/episode_bench.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/episode_store.h"

namespace egowam::data {
namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string fmt(double value, int precision) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", precision, value);
  return buffer;
}

}  // namespace

std::string run_episode_bench(const EpisodeBenchOptions& options) {
  if (options.episodes < 1 || options.random_reads < 1) fail("bench io: --episodes and --reads must be >= 1");
  const bool temporary = options.dir.empty();
  const std::string dir = temporary ? (std::filesystem::temp_directory_path() /
                                       ("egowam_bench_io_" + std::to_string(getpid()))).string()
                                    : options.dir;
  fs::ensure_dir(dir);

  // Episodes are generated once (robot: ego + two wrist cameras) and written per level.
  data::SyntheticOptions synthetic;
  synthetic.length = options.length;
  synthetic.height = options.height;
  synthetic.width = options.width;
  std::vector<Episode> episodes;
  for (int i = 0; i < options.episodes; ++i)
    episodes.push_back(data::make_synthetic_episode(i % 2 ? "human" : "robot",
                                                    derive_seed(options.seed, "bench/io/" + std::to_string(i)),
                                                    synthetic));
  double raw_mb = 0;
  int64_t frames = 0;
  for (const Episode& ep : episodes) {
    for (const auto& [name, cam] : ep.cameras) raw_mb += cam.rgb.size() / 1e6;
    frames += ep.length();
  }

  std::ostringstream out;
  out << "episode store: " << options.episodes << " synthetic episodes (robot/human alternating), "
      << options.length << " frames, " << options.width << "x" << options.height << " images, "
      << fmt(raw_mb, 1) << " MB raw rgb\n";
  out << "  deflate  write ep/s  write MB/s (raw)  file MB  ratio  full read ep/s  random frame/s (open)  "
         "random frame/s (reopen)\n";
  for (int level : options.compression) {
    io::WriteOptions write_options;
    write_options.compression = level;
    std::vector<std::string> paths;
    for (int i = 0; i < options.episodes; ++i) paths.push_back(fs::join(dir, "ep_" + std::to_string(i) + "_z" + std::to_string(level) + ".h5"));

    auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < options.episodes; ++i) io::write_episode(paths[i], episodes[i], write_options);
    const double write_s = seconds_since(start);
    double file_mb = 0;
    for (const auto& p : paths) file_mb += std::filesystem::file_size(p) / 1e6;

    start = std::chrono::steady_clock::now();
    int64_t checksum = 0;
    for (const auto& p : paths) checksum += io::read_episode(p).cameras.at("ego").rgb[0];
    const double read_s = seconds_since(start);

    // Random (episode, frame) reads of the ego camera, readers kept open.
    std::vector<io::EpisodeReader> readers;
    for (const auto& p : paths) readers.emplace_back(p, false);
    uint64_t state = derive_seed(options.seed, "bench/io/random");
    auto next = [&state] {
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      return state >> 33;
    };
    start = std::chrono::steady_clock::now();
    for (int r = 0; r < options.random_reads; ++r) {
      const io::EpisodeReader& reader = readers[next() % readers.size()];
      checksum += reader.rgb("ego", static_cast<int64_t>(next() % reader.length()))[0];
    }
    const double random_s = seconds_since(start);

    // The same with a fresh open per frame (validates all small arrays each time).
    const int reopen_reads = std::max(1, options.random_reads / 10);
    start = std::chrono::steady_clock::now();
    for (int r = 0; r < reopen_reads; ++r) {
      io::EpisodeReader reader(paths[next() % paths.size()], false);
      checksum += reader.rgb("ego", static_cast<int64_t>(next() % reader.length()))[0];
    }
    const double reopen_s = seconds_since(start);
    log_debug("bench io: checksum ", checksum);

    char line[256];
    std::snprintf(line, sizeof(line), "  %7d  %10s  %16s  %7s  %5s  %14s  %21s  %23s\n", level,
                  fmt(options.episodes / write_s, 1).c_str(), fmt(raw_mb / write_s, 1).c_str(), fmt(file_mb, 2).c_str(),
                  fmt(raw_mb / file_mb, 1).c_str(), fmt(options.episodes / read_s, 1).c_str(),
                  fmt(options.random_reads / random_s, 0).c_str(), fmt(reopen_reads / reopen_s, 0).c_str());
    out << line;
    for (const auto& p : paths) std::filesystem::remove(p);
  }
  out << "  (" << frames << " frames per level; random reads: " << options.random_reads << " with open readers, "
      << std::max(1, options.random_reads / 10) << " reopening)\n";
  if (temporary) std::filesystem::remove_all(dir);
  return out.str();
}

}  // namespace egowam::data
