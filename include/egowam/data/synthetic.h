#pragma once
// SYNTHETIC episode generator for tests, the demo and benchmarks. This is NOT the simulator
// (the MuJoCo simulator lives in sim/): nothing here is physical. It produces small episodes
// in the egowam layout whose poses move smoothly and whose images are cheap but not constant:
//
//  - robot: a static ego camera at head height looking at a table; two end effectors moving
//    smoothly (minimum-jerk position, slerped rotation) between random waypoints; wrist
//    cameras riding on the end effectors; 14 joint values (per arm 6 joints + gripper) that
//    follow their own smooth waypoints and are NOT kinematically consistent with the poses.
//  - human: a moving head camera (smooth random rotation and translation) and two hands that
//    move faster; no wrist cameras, no joints.
//
// Images are drawn with OpenCV: a checkered table (ray-plane intersection per pixel), coloured
// spheres standing on it, and end-effector/hand markers (a disc coloured by gripper state and
// a line along the approach axis), all projected through K and T_world_cam. Optional depth
// (metres along the optical axis), segmentation ids (-1 background, 0 table, 1.. objects,
// 100/101 left/right end effector) and 3D tracks (points on the table, objects and end
// effectors; visibility = inside the ego image, no occlusion). Every value follows from the
// seed (egowam::derive_seed) and the options.
#include <cstdint>
#include <string>
#include <vector>

#include "egowam/io/dataset.h"
#include "egowam/io/episode.h"

namespace egowam {
class Config;
}

namespace egowam::data {

/// Options of the synthetic generator.
struct SyntheticOptions {
  /// Frames per episode.
  int length = 60;
  /// Frame rates; they differ by default so that resampling code sees both.
  double fps_robot = 15.0;
  double fps_human = 30.0;
  /// Image size of every camera.
  int height = 64;
  int width = 64;
  /// Robot wrist cameras (camera/wrist_left, camera/wrist_right).
  bool wrist_cameras = true;
  /// Optional camera/<name>/depth and camera/<name>/segmentation.
  bool depth = false;
  bool segmentation = false;
  /// Number of 3D track points (0: no tracks/ keys).
  int num_tracks = 0;
  /// Mean seconds between waypoints: hands move faster than robot end effectors.
  double segment_s_robot = 1.0;
  double segment_s_human = 0.5;
  std::string task = "synthetic_reach";

  /// From the `synthetic.*` keys of a config (configs/io/demo.yaml); absent keys keep the
  /// defaults above.
  static SyntheticOptions from_config(const Config& config);
};

/// One synthetic episode of `embodiment` ("robot" or "human"); the same (embodiment, seed,
/// options) always give the same episode.
Episode make_synthetic_episode(const std::string& embodiment, uint64_t seed, const SyntheticOptions& options = {});

/// Writes a dataset folder with `robot_episodes` robot and `human_episodes` human synthetic
/// episodes (episode i of an embodiment uses derive_seed(seed, "synthetic/<embodiment>/<i>")).
/// The last round(count * val_fraction) episodes of each embodiment go to split "val", the rest "train".
std::vector<io::EpisodeEntry> write_synthetic_dataset(const std::string& dir, int robot_episodes, int human_episodes,
                                                  uint64_t seed, const SyntheticOptions& options = {},
                                                  bool overwrite = false, double val_fraction = 0.2);

}  // namespace egowam::data
