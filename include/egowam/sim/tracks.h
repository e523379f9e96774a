#pragma once
// Ground-truth 3D tracks: points sampled on the ego image at regular query frames, located
// in 3D by ray casting (mj_ray), attached to the body they hit and followed through time.
#include <cstdint>
#include <vector>

#include "egowam/io/episode.h"
#include "egowam/sim/world.h"

namespace egowam::sim {

/// The kinematic state of one frame (enough to re-pose every body and camera).
struct SimState {
  std::vector<double> qpos, mocap_pos, mocap_quat;
};
SimState save_state(const World& world);
/// Restores `state` and recomputes body, geom and camera poses (no dynamics).
void restore_kinematics(World& world, const SimState& state);

struct TrackOptions {
  /// Points in all (split evenly over the query frames).
  int num_points = 64;
  /// A query frame every this many frames, starting at frame 0.
  int query_every = 30;
};

/// What body `body` of `world` is (Tracks::part): the agent's (robot arm and jaw bodies, human
/// hands, by name), a task object (it or a body above it has a joint), else the static scene.
TrackPart track_part(const World& world, int body);

/// Tracks over `states` (one per frame) seen from `camera` at width x height (intrinsics as
/// World::intrinsics). `body_ids` (optional) receives the body each point is attached to, and
/// Tracks::part what that body is (track_part).
/// A point is visible at a frame when it projects inside the image and the first surface
/// on the ray from the camera lies within 1 cm of it.
Tracks ground_truth_tracks(World& world, const std::vector<SimState>& states, int camera, int width, int height,
                           const TrackOptions& options, uint64_t seed, std::vector<int>* body_ids = nullptr);

}  // namespace egowam::sim
