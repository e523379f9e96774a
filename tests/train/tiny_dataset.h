#pragma once
// The training tests' dataset: 3 robot + 3 human synthetic episodes of 40 frames with 48 3D
// tracks, all in the train split, under a per-process folder (CTest runs a suite's tests in
// parallel processes).
#include <unistd.h>

#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "egowam/core/config.h"
#include "egowam/core/fs.h"
#include "egowam/data/action_chunk.h"
#include "egowam/data/stats.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/episode_store.h"
#include "egowam/train/loader.h"

namespace egowam::testing {

/// Writes the dataset to <root>/data, root = <tmp>/<prefix>_<pid> (emptied first); returns root.
inline std::string write_tiny_training_dataset(const std::string& prefix) {
  const std::string root = (std::filesystem::temp_directory_path() / (prefix + "_" + std::to_string(getpid()))).string();
  std::filesystem::remove_all(root);
  data::SyntheticOptions options;
  options.length = 40;
  options.num_tracks = 48;
  data::write_synthetic_dataset(fs::join(root, "data"), 3, 3, /*seed=*/7, options, false, /*val_fraction=*/0.0);
  return root;
}

/// The co-training loader of `config`'s training data (train.data.*), with its normaliser
/// computed from them and LoaderOptions::from_config's options as `adjust` changes them.
inline std::unique_ptr<train::CoTrainLoader> loader_of(const Config& config,
                                                       const std::function<void(train::LoaderOptions&)>& adjust) {
  auto episodes = train::training_episodes(config);
  std::vector<std::string> embodiments;
  for (const auto& [e, _] : episodes) embodiments.push_back(e);
  auto specs = data::chunk_specs_for(config, embodiments);
  std::vector<data::EpisodeSource> sources;
  for (const auto& [e, entries] : episodes)
    for (const auto& entry : entries)
      sources.push_back({entry.path, e, [p = entry.path] { return io::read_episode(p, {false, false}); }});
  auto stats = data::compute_stats(sources, specs, data::StatsOptions{}, "test");
  train::LoaderOptions o = train::LoaderOptions::from_config(config, embodiments);
  adjust(o);
  return std::make_unique<train::CoTrainLoader>(episodes, specs, stats, o);
}

}  // namespace egowam::testing
