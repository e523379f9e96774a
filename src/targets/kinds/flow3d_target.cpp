// The `flow3d` target kind: camera-stabilised 3D flow of query points from the episode's point tracks
// (targets/flow3d.h). The loader computes it at load time from the tracks (so that image
// augmentation moves the query points with the image); `prepare` caches it for inspection.
#include "egowam/targets/target_kind.h"

#include <nlohmann/json.hpp>

#include "egowam/core/error.h"
#include "egowam/io/import/point_tracks.h"
#include "egowam/targets/flow3d.h"
#include "targets/kinds/computer_base.h"

namespace egowam::targets {
namespace {

using json = nlohmann::json;

class Flow3dComputer : public ComputerBase {
 public:
  explicit Flow3dComputer(const Config& config) : ComputerBase(config) {
    options_.num_queries = config.get<int>("targets.flow3d.num_queries", 256);
    options_.seed = config.get<uint64_t>("targets.flow3d.seed", 0);
    options_.scene_only = flow3d_scene_only(config);
    check(options_.num_queries > 0, config.source(), ": targets.flow3d.num_queries = ", options_.num_queries,
          " must be positive");
  }
  std::string kind() const override { return "flow3d"; }
  json version_fields() const override {
    json v = {{"num_queries", options_.num_queries}, {"seed", options_.seed}, {"encoder_hash", "tracks"}};
    if (options_.scene_only) v["points"] = "scene";  // recorded only when on: older caches stay current
    return v;
  }
  EpisodeTargets compute(const Episode& episode, const std::string& source) override {
    EpisodeTargets out;
    out.kind = kind();
    timesteps(episode, out);
    io::import::PointTracks tracks = io::import::tracks_from_episode(episode, source);
    const int64_t V = static_cast<int64_t>(out.t.size()), M = options_.num_queries;
    auto& uv = out.arrays["query_uv"];
    auto& xyz = out.arrays["xyz_cam"];
    auto& flow = out.arrays["flow"];
    auto& mask = out.arrays["mask"];
    uv.shape = {V, M, 2};
    xyz.shape = flow.shape = {V, M, 3};
    mask.shape = {V, M};
    for (int64_t v = 0; v < V; ++v) {
      Flow3dTarget f = compute_flow3d(tracks, out.t[v], out.t_future[v], options_);
      uv.values.insert(uv.values.end(), f.query_uv.begin(), f.query_uv.end());
      xyz.values.insert(xyz.values.end(), f.xyz_cam.begin(), f.xyz_cam.end());
      flow.values.insert(flow.values.end(), f.flow.begin(), f.flow.end());
      mask.values.insert(mask.values.end(), f.mask.begin(), f.mask.end());
    }
    return out;
  }

 private:
  Flow3dOptions options_;
};

}  // namespace

TargetKind flow3d_target_kind() {
  TargetKind k;
  k.name = "flow3d";
  k.cache_array = "";
  k.needs_images = false;
  k.computer = [](const Config& config) -> std::unique_ptr<TargetComputer> { return std::make_unique<Flow3dComputer>(config); };
  k.point_dims = 3;
  k.point_sampler = [](const Config& config) -> PointQuerySampler {
    const bool scene_only = flow3d_scene_only(config);  // targets.flow3d.points
    return [scene_only](const io::import::PointTracks& tracks, int64_t t, int64_t t_future, int64_t queries,
                        uint64_t seed) {
      Flow3dOptions o;
      o.num_queries = static_cast<int>(queries);
      o.seed = seed;
      o.scene_only = scene_only;
      Flow3dTarget f = compute_flow3d(tracks, t, t_future, o);
      PointQueryTarget out;
      out.query_uv = std::move(f.query_uv);
      out.xyz_cam = std::move(f.xyz_cam);
      out.value = std::move(f.flow);
      out.mask = std::move(f.mask);
      out.point_index = std::move(f.point_index);
      return out;
    };
  };
  return k;
}

}  // namespace egowam::targets
