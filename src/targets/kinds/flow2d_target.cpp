// The `flow2d` target kind: image-plane motion of the query points, ego-motion left in (issue 45;
// the control for the paper's third design principle, that a world target should separate the
// camera's motion from the scene's). The queries are flow3d's (targets/flow3d.h: drawn uniformly
// over the ego image at t among the points visible there); a query's target is where its point
// projects in the ego image at t_future minus where it is at t, in fractions of the image width
// and height:
//     value = ((u_{t+T} - u_t) / W, (v_{t+T} - v_t) / H),  u_{t+T} = proj(K, X_{t+T} in camera t+T)
// A static point moves whenever the head does. Masked where the point is lost or leaves the image
// by t_future. targets.flow2d.points: all | scene (as targets.flow3d.points).
#include "egowam/targets/target_kind.h"

#include <nlohmann/json.hpp>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/targets/flow3d.h"
#include "targets/kinds/computer_base.h"

namespace egowam::targets {
namespace {

using json = nlohmann::json;

bool scene_only(const Config& config) { return scene_only_points(config, "targets.flow2d.points"); }

PointQueryTarget flow2d(const io::import::PointTracks& tracks, int64_t t, int64_t t_future, int64_t queries,
                        uint64_t seed, bool scene) {
  Flow3dOptions o;
  o.num_queries = static_cast<int>(queries);
  o.seed = seed;
  o.scene_only = scene;
  o.stabilise = false;  // the future point in the camera at t_future: ego-motion stays in
  Flow3dTarget f = compute_flow3d(tracks, t, t_future, o);
  PointQueryTarget out;
  out.query_uv = std::move(f.query_uv);  // the loader calls this per sample: no copies
  out.xyz_cam = std::move(f.xyz_cam);
  out.point_index = std::move(f.point_index);
  out.value.assign(static_cast<size_t>(queries) * 2, 0.f);
  out.mask.assign(static_cast<size_t>(queries), 0);
  for (int64_t q = 0; q < queries; ++q) {
    if (!f.mask[q]) continue;
    const float* x = out.xyz_cam.data() + 3 * q;
    const Eigen::Vector3d future(x[0] + f.flow[3 * q], x[1] + f.flow[3 * q + 1], x[2] + f.flow[3 * q + 2]);
    Eigen::Vector2d uv;
    if (!project(tracks.K, tracks.width, tracks.height, future, &uv)) continue;  // out of view at t_future
    out.value[2 * q] = static_cast<float>((uv.x() - out.query_uv[2 * q]) / tracks.width);
    out.value[2 * q + 1] = static_cast<float>((uv.y() - out.query_uv[2 * q + 1]) / tracks.height);
    out.mask[q] = 1;
  }
  return out;
}

class Flow2dComputer : public ComputerBase {
 public:
  explicit Flow2dComputer(const Config& config) : ComputerBase(config) {
    queries_ = config.get<int64_t>("targets.flow2d.num_queries", 256);
    seed_ = config.get<uint64_t>("targets.flow2d.seed", 0);
    scene_ = scene_only(config);
    check(queries_ > 0, config.source(), ": targets.flow2d.num_queries = ", queries_, " must be positive");
  }
  std::string kind() const override { return "flow2d"; }
  json version_fields() const override {
    return {{"num_queries", queries_}, {"seed", seed_}, {"encoder_hash", "tracks"}, {"points", scene_ ? "scene" : "all"}};
  }
  EpisodeTargets compute(const Episode& episode, const std::string& source) override {
    EpisodeTargets out;
    out.kind = kind();
    timesteps(episode, out);
    const io::import::PointTracks tracks = io::import::tracks_from_episode(episode, source);
    const int64_t V = static_cast<int64_t>(out.t.size());
    auto& uv = out.arrays["query_uv"];
    auto& flow = out.arrays["flow2d"];
    auto& mask = out.arrays["mask"];
    uv.shape = flow.shape = {V, queries_, 2};
    mask.shape = {V, queries_};
    for (int64_t v = 0; v < V; ++v) {
      const PointQueryTarget f = flow2d(tracks, out.t[v], out.t_future[v], queries_, seed_, scene_);
      uv.values.insert(uv.values.end(), f.query_uv.begin(), f.query_uv.end());
      flow.values.insert(flow.values.end(), f.value.begin(), f.value.end());
      mask.values.insert(mask.values.end(), f.mask.begin(), f.mask.end());
    }
    return out;
  }

 private:
  int64_t queries_ = 256;
  uint64_t seed_ = 0;
  bool scene_ = false;
};

}  // namespace

TargetKind flow2d_target_kind() {
  TargetKind k;
  k.name = "flow2d";
  k.cache_array = "";
  k.needs_images = false;
  k.computer = [](const Config& config) -> std::unique_ptr<TargetComputer> { return std::make_unique<Flow2dComputer>(config); };
  k.point_dims = 2;
  k.point_sampler = [](const Config& config) -> PointQuerySampler {
    const bool scene = scene_only(config);
    return [scene](const io::import::PointTracks& tracks, int64_t t, int64_t t_future, int64_t queries, uint64_t seed) {
      return flow2d(tracks, t, t_future, queries, seed, scene);
    };
  };
  return k;
}

}  // namespace egowam::targets
