#include "egowam/pipeline/demo.h"

#include "egowam/core/config.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/io/dataset.h"
#include "egowam/data/stats.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/episode_store.h"
#include "egowam/io/inspect.h"

namespace egowam::pipeline {

DemoResult run_demo(const Config& config, std::ostream& out) {
  DemoResult result;
  result.out_dir = config.get<std::string>("demo.out", "runs/demo");
  const int robot = config.get<int>("demo.episodes.robot", 4);
  const int human = config.get<int>("demo.episodes.human", 4);
  const uint64_t seed = config.get<uint64_t>("seed", 0);
  if (robot < 1 || human < 1)
    fail(config.source(), ": demo.episodes = {robot: ", robot, ", human: ", human, "}, expected at least 1 of each");
  data::SyntheticOptions options = data::SyntheticOptions::from_config(config);

  // The resolved config goes first, so even a failed run says what it tried.
  fs::ensure_dir(result.out_dir);
  result.config_path = fs::join(result.out_dir, "config.yaml");
  config.save(result.config_path);
  result.dataset_dir = fs::join(result.out_dir, "dataset");
  log_info("demo: writing ", robot, " robot + ", human, " human synthetic episodes (", options.length, " frames, ",
           options.width, "x", options.height, ") to ", result.dataset_dir);
  data::write_synthetic_dataset(result.dataset_dir, robot, human, seed, options, /*overwrite=*/true);

  io::Dataset dataset = io::Dataset::open(result.dataset_dir);
  result.episodes = dataset.size();
  result.frames = dataset.total_frames();
  std::string summary = io::inspect_dataset(result.dataset_dir);
  summary += "\n" + io::inspect_episode(dataset.episodes_of("robot").front().path);
  summary += "\n" + io::inspect_episode(dataset.episodes_of("human").front().path);

  // Normaliser over the whole dataset (poses only), saved beside the manifest.
  std::vector<data::EpisodeSource> sources;
  for (const auto& entry : dataset.episodes()) {
    std::string path = entry.path;
    sources.push_back({path, entry.embodiment, [path] {
                         io::ReadOptions read;
                         read.images = false;
                         read.tracks = false;
                         return io::read_episode(path, read);
                       }});
  }
  auto specs = data::chunk_specs_for(config, dataset.embodiments());
  data::NormalizerStats stats =
      data::compute_stats(sources, specs, data::StatsOptions::from_config(config), result.dataset_dir);
  const std::string stats_path = fs::join(result.dataset_dir, "stats.json");
  stats.save(stats_path);
  summary += "\nnormaliser (" + stats_path + ")\n" + data::format_stats_table(stats);

  result.summary_path = fs::join(result.out_dir, "inspect.txt");
  fs::write_text_atomic(result.summary_path, summary);
  out << summary;
  log_info("demo: ", result.episodes, " episodes, ", result.frames, " frames in ", result.dataset_dir,
           "; config ", result.config_path, ", summary ", result.summary_path);
  return result;
}

}  // namespace egowam::pipeline
