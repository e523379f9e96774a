// The `flow3d` target kind: camera-stabilised 3D flow of query points from the episode's point tracks
// (targets/flow3d.h). The loader computes it at load time from the tracks (so that image
// augmentation moves the query points with the image); `prepare` caches it for inspection.
#include "egowam/targets/target_kind.h"

#include <nlohmann/json.hpp>

#include <opencv2/imgproc.hpp>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/io/import/point_tracks.h"
#include "egowam/targets/flow3d.h"
#include "egowam/targets/picture.h"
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

void draw_flow(cv::Mat& canvas, const io::import::PointTracks& tracks, const Flow3dTarget& f, int scale,
               const cv::Scalar& color) {
  for (size_t q = 0; q < f.mask.size(); ++q) {
    if (!f.mask[q]) continue;
    const Eigen::Vector3d x(f.xyz_cam[q * 3], f.xyz_cam[q * 3 + 1], f.xyz_cam[q * 3 + 2]);
    const Eigen::Vector3d s(f.flow[q * 3], f.flow[q * 3 + 1], f.flow[q * 3 + 2]);
    const Eigen::Vector3d a = tracks.K * x, b = tracks.K * (x + s);
    if (a.z() <= 0 || b.z() <= 0) continue;
    cv::Point pa(static_cast<int>(a.x() / a.z() * scale), static_cast<int>(a.y() / a.z() * scale));
    cv::Point pb(static_cast<int>(b.x() / b.z() * scale), static_cast<int>(b.y() / b.z() * scale));
    cv::circle(canvas, pa, 1, color, -1);
    if (s.norm() > 1e-3) cv::arrowedLine(canvas, pa, pb, color, 1, cv::LINE_AA, 0, 0.25);
  }
}

// flow3d.png: the frame at t with each query's stabilised flow (green) as an arrow from X_t to
// X_t + s projected with K (static background stays a dot), the unstabilised flow (red) beside.
std::vector<std::string> flow3d_picture(const Config& config, const PictureInput& in) {
  if (!in.episode->tracks) {
    log_warn(in.episode_path, ": no tracks/, flow3d picture skipped");
    return {};
  }
  io::import::PointTracks tracks = io::import::tracks_from_episode(*in.episode, in.episode_path);
  Flow3dOptions opt;
  opt.num_queries = config.get<int>("targets.flow3d.num_queries", 256);
  opt.scene_only = flow3d_scene_only(config);
  Flow3dTarget stabilised = compute_flow3d(tracks, in.t, in.t_future, opt);
  opt.stabilise = false;
  Flow3dTarget raw = compute_flow3d(tracks, in.t, in.t_future, opt);
  cv::Mat left = frame_bgr(*in.camera, in.t, in.scale), right = frame_bgr(*in.camera, in.t, in.scale), both;
  draw_flow(left, tracks, stabilised, in.scale, cv::Scalar(0, 255, 0));
  draw_flow(right, tracks, raw, in.scale, cv::Scalar(0, 0, 255));
  cv::hconcat(left, right, both);
  const std::string path = fs::join(in.out_dir, "flow3d.png");
  write_png(path, both);
  return {path};
}

}  // namespace

TargetKind flow3d_target_kind() {
  TargetKind k;
  k.name = "flow3d";
  k.cache_array = "";
  k.needs_images = false;
  k.computer = [](const Config& config) -> std::unique_ptr<TargetComputer> { return std::make_unique<Flow3dComputer>(config); };
  k.picture = flow3d_picture;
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
