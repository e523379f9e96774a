#pragma once
// Recording scripted demonstrations into the episode format (DESIGN.md "Episode store"):
// ego RGB (and wrist RGB for the robot) at 30 Hz, camera poses and intrinsics, EE/hand
// poses, grippers, joints, and ground-truth 3D tracks.
//
// Every embodiment records the same quantities (DESIGN.md "Aligned action channel"):
//   pose/<side>/T_world_ee  the grasp frame (geometry/grasp_frame.h): robot, eef_link between
//                           the jaw pads from FK of the measured joints; human, the palm's
//                           grasp frame (human.h), measured
//   gripper                 the commanded normalised closure, 0 open ... 1 closed (robot: the
//                           gripper command; human: the finger closure command, not the
//                           measured aperture, which lags the command by the closing time)
//   pose/tracked            human only, and only when a hand is idle: 0 for a hand the
//                           script never uses (it is noise, not an action), else 1
#include <cstdint>
#include <string>

#include "egowam/io/episode.h"
#include "egowam/sim/simulation.h"
#include "egowam/sim/tracks.h"

namespace egowam::sim {

struct RecordOptions {
  /// Ego and wrist images are image_size x image_size. Default: 64.
  int image_size = 64;
  /// Render and record cameras at all (false: poses and state only, for success-rate runs).
  bool images = true;
  /// Record wrist cameras (robot only). Default: true.
  bool wrist = true;
  /// Record ego depth (metres). Default: false.
  bool depth = false;
  /// Ground-truth tracks (num_points 0: none).
  TrackOptions tracks;
  /// Control and recording rate. Default: 30.
  double fps = 30.0;
  /// Seconds recorded after the script ends, for objects to settle. Default: 0.6.
  double settle_s = 0.6;
};

/// Appends the current frame of `sim` to `episode` (images, poses, grippers, joints).
void record_frame(Simulation& sim, const RecordOptions& options, Episode& episode);

struct DemoResult {
  Episode episode;
  bool success = false;
  bool unstable = false;  ///< the physics went unstable (World::unstable)
  /// The most constraints and MuJoCo stack values a step needed (World::max_*_used).
  int max_constraints = 0, max_stack = 0;
  int stage = 0;
  double score = 0;
};

/// Runs the scripted demonstrator for `spec` and records it.
DemoResult record_demonstration(const EpisodeSpec& spec, const RecordOptions& options);

/// Scene label stored in the episode: "lab", "wild", plus "+novel-objects"/"+novel-scene".
std::string scene_label(const EpisodeSpec& spec);

}  // namespace egowam::sim
