#include "egowam/targets/viz.h"

#include <filesystem>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/data/action_chunk.h"
#include "egowam/io/episode_store.h"
#include "egowam/targets/cache.h"
#include "egowam/targets/target_kind.h"

namespace egowam::targets {

std::vector<std::string> viz_targets(const Config& config, const std::string& episode_path, const std::string& out_dir,
                                     int64_t t) {
  Episode episode = io::read_episode(episode_path);
  auto cam_it = episode.cameras.find("ego");
  if (cam_it == episode.cameras.end()) fail(episode_path, ": episode has no camera/ego");
  const CameraStream& cam = cam_it->second;
  std::vector<int64_t> ts, futures;
  target_timesteps(episode.t_ns, data::ChunkSpec::from_config(config, episode.meta.embodiment).horizon_s, &ts, &futures);
  if (ts.empty()) fail(episode_path, ": episode is shorter than the horizon; nothing to show");
  if (t < 0 || t >= static_cast<int64_t>(ts.size()))
    fail(episode_path, ": --t ", t, " outside the valid timesteps 0..", ts.size() - 1);
  PictureInput in;
  in.episode = &episode;
  in.camera = &cam;
  in.episode_path = episode_path;
  in.out_dir = out_dir;
  in.t = t;
  in.t_future = futures[t];
  in.scale = std::max(1, 256 / std::max(cam.width, cam.height));
  fs::ensure_dir(out_dir);
  std::vector<std::string> written;
  for (const auto& kind : target_kind_registry()) {
    if (!kind.picture) continue;
    for (auto& path : kind.picture(config, in)) written.push_back(std::move(path));
  }
  for (const auto& p : written) log_info("viz-targets: wrote ", p);
  return written;
}

}  // namespace egowam::targets
