#pragma once
// Normaliser statistics of a dataset: per embodiment, per-dimension q01/q99 of the action
// (every step of every chunk at every valid frame, pooled over steps) and of the proprio
// (every valid frame), computed exactly with bounded memory (data/quantile.h). Episodes are
// re-read once per pass, poses only.
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "egowam/data/action_chunk.h"
#include "egowam/io/dataset.h"
#include "egowam/data/normalizer.h"
#include "egowam/data/quantile.h"
#include "egowam/io/episode.h"

namespace egowam {
class Config;
}

namespace egowam::data {

struct StatsOptions {
  /// Lower and upper quantile. Defaults: 0.01, 0.99 (paper).
  double q_low = 0.01, q_high = 0.99;
  QuantileOptions quantiles;
  /// Physical floors on q99 - q01 per kind of dimension: below it a dimension is degenerate
  /// (normalizer.h). Defaults: 1 mm of position, 0.5 deg (0.0087 rad; also per rot6d
  /// component, which a small rotation moves by about its angle), 1e-3 of gripper closure.
  double floor_position_m = 1e-3, floor_rotation = 0.0087, floor_gripper = 1e-3;
  /// Bound on |normalised value| (0: none). Default: 2.
  double clip = 2.0;
  /// data.stats.{q_low, q_high, bins, buffer_values, clip, floor.{position, rotation, gripper}}.
  static StatsOptions from_config(const Config& config);
  /// The floor of every dimension of one step (action or proprio) in layout `rep`.
  std::vector<double> floors(RotationRep rep) const;
};

/// One episode as the statistics see it.
struct EpisodeSource {
  std::string name;        // usually the file path; named in errors
  std::string embodiment;  // from the manifest
  /// Loads the episode; images are not needed (poses, timestamps, grippers).
  std::function<Episode()> load;
};

/// Stats for every embodiment in `specs` over the episodes of that embodiment; episodes of
/// other embodiments are skipped. Throws naming `dataset` and the embodiment when `specs`
/// names an embodiment with no episodes, and naming the episode when one is shorter than its
/// horizon or has bad poses. Records the chunk specs in the attributes.
NormalizerStats compute_stats(const std::vector<EpisodeSource>& episodes, const std::map<std::string, ChunkSpec>& specs,
                              const StatsOptions& options, const std::string& dataset);

/// The episodes of a dataset as stats sources (poses read from the HDF5 files, no images).
std::vector<EpisodeSource> episode_sources(const io::Dataset& dataset);

/// Stats of a dataset folder under `config` (data.horizon_s.*, data.chunk_k, data.rotation,
/// data.embodiments, data.stats.*). Throws naming the dataset and the embodiment when the
/// config names one the dataset lacks.
NormalizerStats compute_dataset_stats(const io::Dataset& dataset, const Config& config);

/// `egowam stats`: computes the stats of the dataset folder `dir`, writes dir/stats.json and
/// the resolved config dir/stats.config.yaml (both atomically) and returns the stats.
NormalizerStats run_stats(const std::string& dir, const Config& config);

/// The chunk spec of each embodiment the config names: data.embodiments when set (a list),
/// else every embodiment in `present`.
std::map<std::string, ChunkSpec> chunk_specs_for(const Config& config, const std::vector<std::string>& present);

/// Names of the values of one step ("left.x", ..., "right.gripper") for tables.
std::vector<std::string> step_dim_names(RotationRep rep);
/// A per-embodiment table of q01/q99 per dimension (degenerate ones marked), for the terminal.
std::string format_stats_table(const NormalizerStats& stats);

}  // namespace egowam::data
