#include "egowam/targets/flow3d.h"

#include <cmath>
#include <limits>
#include <random>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/runtime.h"
#include "egowam/geometry/se3.h"

namespace egowam::targets {
namespace {

Eigen::Vector3d transform(const Eigen::Matrix4d& T, const Eigen::Vector3d& p) {
  return T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>();
}

}  // namespace

bool project(const Eigen::Matrix3d& K, int width, int height, const Eigen::Vector3d& p_cam, Eigen::Vector2d* uv) {
  if (!(p_cam.z() > 1e-6)) return false;
  const Eigen::Vector3d h = K * p_cam;
  const double u = h.x() / h.z(), v = h.y() / h.z();
  if (!(u >= 0 && u < width && v >= 0 && v < height)) return false;
  if (uv) *uv = Eigen::Vector2d(u, v);
  return true;
}

bool scene_only_points(const Config& config, const std::string& key) {
  const std::string points = config.get<std::string>(key, "all");
  check(points == "all" || points == "scene", config.source(), ": ", key, " = '", points, "' (all | scene)");
  return points == "scene";
}

bool flow3d_scene_only(const Config& config) { return scene_only_points(config, "targets.flow3d.points"); }

Flow3dTarget compute_flow3d(const io::import::PointTracks& tracks, int64_t t, int64_t t_future, const Flow3dOptions& options) {
  check(t >= 0 && t < tracks.num_frames && t_future >= t && t_future < tracks.num_frames, tracks.source,
        ": flow3d frames t=", t, ", t_future=", t_future, " outside the ", tracks.num_frames, " tracked frames");
  check(options.num_queries > 0, "flow3d: num_queries must be positive, got ", options.num_queries);
  const int M = options.num_queries;
  const Eigen::Matrix4d T_cam_t_world = geo::inverse_rigid(tracks.T_world_cam[t]);

  // Candidates: points visible at t that project into the ego image at t.
  std::vector<int64_t> candidates;
  std::vector<Eigen::Vector2d> candidate_uv;
  check(!options.scene_only || static_cast<int64_t>(tracks.part.size()) == tracks.num_points, tracks.source,
        ": targets.flow3d.points = scene needs tracks that record what each point lies on (tracks/part); these have "
        "none (collected before it was recorded, or imported): collect them anew, or use points: all");
  for (int64_t i = 0; i < tracks.num_points; ++i) {
    if (!tracks.usable(t, i)) continue;
    if (options.scene_only && tracks.part[i] == static_cast<uint8_t>(TrackPart::kAgent)) continue;
    Eigen::Vector2d uv;
    const Eigen::Vector3d p_cam = tracks.frame == io::import::TrackFrame::kCamera ? tracks.point(t, i)
                                                                      : transform(T_cam_t_world, tracks.point(t, i));
    if (!project(tracks.K, tracks.width, tracks.height, p_cam, &uv)) continue;
    candidates.push_back(i);
    candidate_uv.push_back(uv);
  }

  // Uniform over the image: each query draws a pixel uniformly and takes the nearest
  // unused candidate, so dense clusters of tracks are not over-represented.
  std::mt19937_64 rng(derive_seed(options.seed, "flow3d/t=" + std::to_string(t)));
  std::uniform_real_distribution<double> du(0.0, tracks.width), dv(0.0, tracks.height);
  std::vector<uint8_t> used(candidates.size(), 0);
  std::vector<int64_t> chosen;
  const size_t take = std::min<size_t>(static_cast<size_t>(M), candidates.size());
  for (size_t q = 0; q < take; ++q) {
    const Eigen::Vector2d target(du(rng), dv(rng));
    double best = std::numeric_limits<double>::infinity();
    size_t best_j = 0;
    for (size_t j = 0; j < candidates.size(); ++j) {
      if (used[j]) continue;
      const double d = (candidate_uv[j] - target).squaredNorm();
      if (d < best) {
        best = d;
        best_j = j;
      }
    }
    used[best_j] = 1;
    chosen.push_back(static_cast<int64_t>(best_j));
  }

  Flow3dTarget out;
  out.t = t;
  out.t_future = t_future;
  out.query_uv.assign(static_cast<size_t>(M) * 2, 0.f);
  out.xyz_cam.assign(static_cast<size_t>(M) * 3, 0.f);
  out.flow.assign(static_cast<size_t>(M) * 3, 0.f);
  out.mask.assign(static_cast<size_t>(M), 0);
  out.point_index.assign(static_cast<size_t>(M), -1);
  for (size_t q = 0; q < chosen.size(); ++q) {
    const int64_t i = candidates[chosen[q]];
    const Eigen::Vector3d x_now_cam = tracks.point_in_camera(t, i, t);  // X_t, camera at t
    out.point_index[q] = static_cast<int32_t>(i);
    out.query_uv[q * 2 + 0] = static_cast<float>(candidate_uv[chosen[q]].x());
    out.query_uv[q * 2 + 1] = static_cast<float>(candidate_uv[chosen[q]].y());
    for (int k = 0; k < 3; ++k) out.xyz_cam[q * 3 + k] = static_cast<float>(x_now_cam[k]);
    if (!tracks.usable(t_future, i)) continue;  // lost by t+T: masked
    // X~_{t+T}: the future position in the camera at t (stabilised) or at t+T (raw).
    const Eigen::Vector3d x_future = tracks.point_in_camera(t_future, i, options.stabilise ? t : t_future);
    const Eigen::Vector3d s = x_future - x_now_cam;  // [3], metres
    for (int k = 0; k < 3; ++k) out.flow[q * 3 + k] = static_cast<float>(s[k]);
    out.mask[q] = 1;
  }
  return out;
}

}  // namespace egowam::targets
