#include "egowam/data/bench.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>
#include <sstream>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/data/action_chunk.h"
#include "egowam/io/dataset.h"
#include "egowam/data/quantile.h"
#include "egowam/data/stats.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/episode_store.h"

namespace egowam::data {
namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string fmt(const char* format, double a, double b = 0, double c = 0, double d = 0) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), format, a, b, c, d);
  return buffer;
}

// The dataset folder; a temporary one (and its parent) is removed on exit.
struct TempDir {
  std::string path;
  bool owned = false;
  ~TempDir() {
    if (owned) {
      std::error_code ignored;
      std::filesystem::remove_all(std::filesystem::path(path).parent_path(), ignored);
    }
  }
};

}  // namespace

std::string run_data_bench(const DataBenchOptions& options) {
  check(options.episodes >= 2, "bench data: --episodes = ", options.episodes, " must be at least 2");
  check(options.samples >= 1, "bench data: --samples must be positive");
  std::ostringstream report;
  TempDir dir;
  if (options.dir.empty()) {
    char pattern[] = "/tmp/egowam_bench_data_XXXXXX";
    check(mkdtemp(pattern) != nullptr, "bench data: cannot create a temporary folder under /tmp");
    dir.path = std::string(pattern) + "/dataset";
    dir.owned = true;
  } else {
    dir.path = options.dir;
  }

  // 1. Generate the dataset.
  SyntheticOptions synthetic;
  synthetic.length = options.length;
  const int robot = options.episodes / 2, human = options.episodes - robot;
  auto start = std::chrono::steady_clock::now();
  write_synthetic_dataset(dir.path, robot, human, options.seed, synthetic, /*overwrite=*/true);
  const double generate_s = seconds_since(start);
  const io::Dataset dataset = io::Dataset::open(dir.path);
  report << "dataset: " << robot << " robot + " << human << " human synthetic episodes, " << options.length
         << " frames each (robot 15 fps, human 30 fps), " << synthetic.height << "x" << synthetic.width
         << " images; generated in " << fmt("%.1f", generate_s) << " s\n";

  // 2. Stats end to end.
  Config config = Config::load("sim-small");
  config.set("data.chunk_k", options.k);
  start = std::chrono::steady_clock::now();
  const NormalizerStats stats = compute_dataset_stats(dataset, config);
  const double stats_s = seconds_since(start);
  int64_t values = 0;
  for (const auto& [embodiment, quantities] : stats.ranges) {
    for (const auto& [name, range] : quantities) values += range.count * range.dims();
  }
  report << "- `egowam stats` end to end (episode reads + chunks k=" << options.k << " + all passes): "
         << values << " values in " << fmt("%.2f", stats_s) << " s = " << fmt("%.3g", values / stats_s)
         << " values/s\n";

  // 3. The estimator alone on in-memory rows, against sorting every column.
  const int dims = 14;
  std::vector<float> rows(static_cast<size_t>(options.quantile_rows) * dims);  // [N, 14]
  std::mt19937 rng(static_cast<uint32_t>(options.seed));
  std::normal_distribution<float> normal;
  std::uniform_real_distribution<float> uniform;
  for (size_t i = 0; i < rows.size(); ++i) rows[i] = uniform(rng) < 0.01f ? 1e4f * normal(rng) : normal(rng);
  int passes = 0;
  start = std::chrono::steady_clock::now();
  const auto exact = exact_quantiles(
      [&](const RowVisitor& visit) {
        const int64_t block = 4096;
        for (int64_t r = 0; r < options.quantile_rows; r += block) {
          visit(&rows[r * dims], std::min(block, options.quantile_rows - r));
        }
      },
      dims, {0.01, 0.99}, QuantileOptions{}, &passes);
  const double exact_s = seconds_since(start);
  start = std::chrono::steady_clock::now();
  double max_diff = 0;
  for (int d = 0; d < dims; ++d) {
    std::vector<float> column(options.quantile_rows);
    for (int64_t r = 0; r < options.quantile_rows; ++r) column[r] = rows[r * dims + d];
    const double q01 = percentile_linear(column, 0.01);
    const double q99 = percentile_linear(std::move(column), 0.99);
    max_diff = std::max({max_diff, std::abs(q01 - exact[0][d]), std::abs(q99 - exact[1][d])});
  }
  const double sort_s = seconds_since(start);
  const double n_values = static_cast<double>(options.quantile_rows) * dims;
  report << "- exact quantiles in memory (" << options.quantile_rows << " x " << dims << ", 1% outliers, " << passes
         << " passes, bounded memory): " << fmt("%.3g", n_values / exact_s) << " values/s; baseline sort per column: "
         << fmt("%.3g", n_values / sort_s) << " values/s; max |difference| " << fmt("%.1g", max_diff) << "\n";

  // 4. Random-access samples: open every episode once, then read random frames.
  start = std::chrono::steady_clock::now();
  std::vector<std::unique_ptr<io::EpisodeReader>> readers;
  std::vector<std::unique_ptr<EpisodePoses>> poses;
  std::vector<ChunkSpec> specs;
  std::vector<int64_t> valid;
  for (const io::EpisodeEntry& entry : dataset.episodes()) {
    readers.push_back(std::make_unique<io::EpisodeReader>(entry.path, false));
    poses.push_back(std::make_unique<EpisodePoses>(readers.back()->episode(), entry.path));
    specs.push_back(ChunkSpec::from_config(config, entry.embodiment));
    valid.push_back(poses.back()->num_valid_frames(specs.back()));
  }
  const double open_s = seconds_since(start);
  std::vector<uint8_t> image;
  std::vector<float> chunk, state;
  std::uniform_int_distribution<size_t> pick_episode(0, readers.size() - 1);
  auto sample = [&](bool images) {
    const size_t e = pick_episode(rng);
    const int64_t t = std::uniform_int_distribution<int64_t>(0, valid[e] - 1)(rng);
    if (images) {
      for (const std::string& camera : readers[e]->camera_names()) {
        image.resize(static_cast<size_t>(readers[e]->height(camera)) * readers[e]->width(camera) * 3);  // [H, W, 3]
        readers[e]->read_rgb(camera, t, image.data());
      }
    }
    chunk.resize(static_cast<size_t>(specs[e].k) * specs[e].dims());  // [k, D]
    state.resize(specs[e].dims());                                     // [D]
    poses[e]->action_chunk(t, specs[e], chunk.data());
    poses[e]->proprio(t, specs[e].rotation, state.data());
  };
  start = std::chrono::steady_clock::now();
  for (int64_t i = 0; i < options.samples; ++i) sample(true);
  const double read_s = seconds_since(start);
  const int64_t chunk_only = options.samples * 20;
  start = std::chrono::steady_clock::now();
  for (int64_t i = 0; i < chunk_only; ++i) sample(false);
  const double chunk_s = seconds_since(start);
  report << "- random-access samples (images of every camera at t + chunk k=" << options.k << " + proprio), "
         << options.samples << " samples, 1 thread: " << fmt("%.0f", options.samples / read_s)
         << " samples/s (opening " << readers.size() << " episodes first: " << fmt("%.2f", open_s) << " s)\n";
  report << "- chunk + proprio alone (poses in memory): " << fmt("%.0f", chunk_only / chunk_s) << " samples/s\n";
  return report.str();
}

}  // namespace egowam::data
