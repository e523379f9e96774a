#pragma once
// Camera-stabilised 3D flow (paper Sec. 4.2, "3D Flow"). For 3D tracks X and ego-camera poses
// T_world_cam, the target over [t, t+T] in the camera frame at t is
//     X~_{t+T} = (T_world_cam_t)^-1 T_world_cam_{t+T} X_{t+T}    (X_{t+T} in camera t+T)
//     s        = X~_{t+T} - X_t                                   (X_t in camera t)
// With world-frame tracks both reduce to mapping the world points through T_world_cam_t^-1,
// so static background gives s = 0 however the head moves. M query points are sampled
// uniformly over the ego image at t among the points visible at t (projected with K); points
// not visible at t+T are masked. Plain C++ (Eigen), no torch.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "egowam/io/import/point_tracks.h"

namespace egowam {
class Config;
}

namespace egowam::targets {

/// How flow targets are sampled.
struct Flow3dOptions {
  /// Number of query points M. Default: 256.
  int num_queries = 256;
  /// Express the future position in the camera at t (true, the target) or leave it in the
  /// camera at t+T (false: raw camera-frame displacement, dominated by ego-motion).
  bool stabilise = true;
  /// Base seed of the query sampling; the sample at frame t uses derive_seed(seed, t).
  uint64_t seed = 0;
  /// Queries on the scene only (targets.flow3d.points: scene): the agent's own arm, gripper or
  /// hand points (PointTracks::part) are never sampled, so the target is how the world moves,
  /// not how the agent does. Needs tracks that record their parts. false: every point (all).
  bool scene_only = false;
};

/// A point-query kind's `points` key (e.g. targets.flow3d.points): false for "all" (the default),
/// true for "scene"; anything else is an error naming the config, the key and the value.
bool scene_only_points(const Config& config, const std::string& key);
/// scene_only_points(config, "targets.flow3d.points").
bool flow3d_scene_only(const Config& config);

/// One flow target: M query points at frame t and their displacement to t_future.
struct Flow3dTarget {
  int64_t t = 0, t_future = 0;
  std::vector<float> query_uv;        // [M, 2], pixels (u right, v down) in the ego image at t
  std::vector<float> xyz_cam;         // [M, 3], X_t in the camera frame at t, metres
  std::vector<float> flow;            // [M, 3], s in the camera frame at t, metres; 0 where masked
  std::vector<uint8_t> mask;          // [M], 1 = visible at t and t_future
  std::vector<int32_t> point_index;   // [M], track index; -1 = padding (fewer visible points than M)
};

/// Pinhole projection of a camera-frame point; false when behind the camera or outside the image.
bool project(const Eigen::Matrix3d& K, int width, int height, const Eigen::Vector3d& p_cam, Eigen::Vector2d* uv);

/// The flow target between frames t and t_future of `tracks`.
Flow3dTarget compute_flow3d(const io::import::PointTracks& tracks, int64_t t, int64_t t_future, const Flow3dOptions& options);

}  // namespace egowam::targets
