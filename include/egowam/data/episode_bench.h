#pragma once
// `egowam bench io`: episode store throughput on synthetic episodes (data/synthetic.h) per
// deflate level: write (episodes/s, MB/s of raw image data), file size, full read, and
// random single-frame reads through open EpisodeReaders and with a fresh open per frame.
#include <cstdint>
#include <string>
#include <vector>

namespace egowam::data {

struct EpisodeBenchOptions {
  /// Folder for the episode files (default: a temporary folder, removed afterwards).
  std::string dir;
  int episodes = 8;
  int length = 60;
  int height = 96;
  int width = 96;
  /// Random frames read per deflate level.
  int random_reads = 2000;
  /// Deflate levels compared (0: uncompressed).
  std::vector<int> compression = {0, 1, 4, 9};
  uint64_t seed = 0;
};

/// Runs the benchmark and returns a plain-text table of the figures.
std::string run_episode_bench(const EpisodeBenchOptions& options);

}  // namespace egowam::data
