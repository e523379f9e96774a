#pragma once
// World-target caches: `egowam prepare --targets flow3d,dino,pixel DATASET` computes, per
// episode and valid timestep t (t_ns[t] + horizon <= t_ns.back(), as for action chunks), the
// target of frame t_future = the frame nearest t_ns[t] + horizon, into one HDF5 file per
// episode under DATASET/targets/<kind>/<episode stem>.h5:
//
//   attribute  version   JSON: kind, code_version, encoder_hash, horizon_s, num_queries, ...
//   t, t_future          [V] int64
//   flow3d: query_uv [V,M,2] f32 (pixels), xyz_cam [V,M,3] f32, flow [V,M,3] f32 (metres,
//           camera frame at t), mask [V,M] u8
//   dino:   features [V,P,D] f32 (patch tokens of frame t_future), attribute grid "[gh, gw]"
//   pixel:  latents [V,C,h,w] f32 (VAE posterior mean / TAEHV latent of frame t_future)
//
// Files are written under a temporary name and renamed when complete, so an interrupted run
// resumes by skipping finished episodes; a file whose version differs from the current one
// (other weights, horizon, query count or code version) is stale and rebuilt, never reused.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "egowam/io/episode.h"

namespace egowam {
class Config;
}

namespace egowam::targets {

/// One array of a target: float32 values with their shape.
struct TargetArray {
  std::vector<int64_t> shape;
  std::vector<float> values;
};

/// Targets of one episode and kind.
struct EpisodeTargets {
  std::string kind;
  std::vector<int64_t> t, t_future;            // [V]
  std::map<std::string, TargetArray> arrays;  // flow/mask/query_uv/xyz_cam, features, latents
  std::map<std::string, std::string> attributes;
};

/// Valid timesteps t of an episode and their future frames for a horizon in seconds.
void target_timesteps(const std::vector<int64_t>& t_ns, double horizon_s, std::vector<int64_t>* t,
                      std::vector<int64_t>* t_future);

/// Path of the cache file of an episode: <dataset>/targets/<kind>/<stem of episode file>.h5.
std::string cache_path(const std::string& dataset_dir, const std::string& kind, const std::string& episode_file);

/// Writes targets to `path` atomically, with `version` as attribute.
void write_target_cache(const std::string& path, const EpisodeTargets& targets, const std::string& version);
/// The version attribute of a cache file, or "" when the file is absent or unreadable.
std::string read_cache_version(const std::string& path);
/// Reads a cache file back; throws naming the file and key.
EpisodeTargets read_target_cache(const std::string& path);

/// What prepare_targets did.
struct PrepareReport {
  int64_t computed = 0;  // episode files (re)computed
  int64_t skipped = 0;   // up to date, reused
  int64_t stale = 0;     // found with another version and rebuilt
  int64_t timesteps = 0;  // timesteps computed
  double seconds = 0;
};

/// Computes the caches of `kinds` for every episode of the dataset in `dataset_dir`, with a
/// progress bar; `force` recomputes up-to-date files too. Writes the resolved config to
/// <dataset>/targets/config.yaml.
PrepareReport prepare_targets(const Config& config, const std::string& dataset_dir,
                              const std::vector<std::string>& kinds, bool force = false);

/// Benchmark: targets per second of each kind over the dataset's first episodes (no cache
/// written); prints one line per kind and returns kind -> targets/s.
std::map<std::string, double> bench_targets(const Config& config, const std::string& dataset_dir,
                                            const std::vector<std::string>& kinds, int max_episodes);

}  // namespace egowam::targets
