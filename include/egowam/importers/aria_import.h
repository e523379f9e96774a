#pragma once
// `egowam import-aria`: a Project Aria recording (MPS outputs + RGB frames) -> human
// episodes in the egowam HDF5 layout (DESIGN.md "Episode store"), see docs/aria.md.
//
// Per frame at device time t (ns):
//   T_world_cam(t)  = T_world_device(t) * T_device_camera      (slerp of the trajectory at t;
//                     T_device_camera of `camera-rgb` from the calibration line nearest t)
//   T_world_ee_{left,right}(t) = hand frames in the world frame (hand_resample.h)
//   gripper(t)      = grip from the thumb-index tip distance (0 without landmarks)
//   rgb             = the frame undistorted to a centred pinhole camera (K) and resized
// Masked hand frames: the episode store has no per-frame validity key, so no masked frame is
// written. A frame where either hand is masked ends the current episode; the next episode
// starts at the next frame with both hands known. Long runs are split into episodes of
// `episode_length_s`; runs (or tails) shorter than `min_episode_s` are dropped and counted.
// Output is all-or-nothing: a new dataset folder (episodes/ + manifest.json) is written
// under a temporary name and renamed into place only when every episode is complete.
#include <cstdint>
#include <string>
#include <vector>

#include "egowam/core/config.h"
#include "egowam/importers/hand_resample.h"

namespace egowam::importers {

struct AriaImportOptions {
  std::string mps_dir;     // MPS output folder (closed_loop_trajectory.csv, ... also under slam/, hand_tracking/)
  std::string frames;      // folder of <t_ns>.png|jpg, or a video
  std::string timestamps;  // the video's timestamps file ("" : looked for beside the video)
  std::string out;         // new dataset folder (io/dataset.h); must not exist or be empty
  bool overwrite = false;  // replace an existing `out`
  std::string task, scene;

  std::string camera_label = "camera-rgb";
  int width = 256, height = 256;  // output image size
  bool undistort = true;          // fisheye -> pinhole (needs FisheyeRadTanThinPrism)
  double pinhole_focal_px = 0;    // output focal length; 0: the fisheye f scaled to the output width
  int calibration_width = 0;      // width the calibration refers to; 0: the frames' width
  std::vector<double> pinhole_K;  // undistort = false: [fx, fy, cx, cy] of the frames as given
  double episode_length_s = 30;
  double min_episode_s = 2;
  double trajectory_max_gap_s = 0.05;            // larger holes in T_world_device: no pose
  std::string frames_without_pose = "error";     // "error" or "drop"
  HandOptions hands;
  int compression = 4;

  /// Reads `import.aria.*` from `config`; absent keys keep the defaults above.
  static AriaImportOptions from_config(const Config& config);
};

/// What an import did.
struct AriaImportSummary {
  int64_t frames = 0;                 // frames found
  int64_t frames_without_pose = 0;    // dropped (frames_without_pose = drop)
  int64_t frames_hand_masked = 0;     // a hand masked -> not written
  int64_t frames_short_run = 0;       // in runs/tails shorter than min_episode_s
  int64_t frames_written = 0;
  double fps = 0;
  bool grip_from_landmarks = false;
  std::string hand_file;
  HandCounts left, right;
  std::vector<std::string> episodes;  // paths written

  /// Several lines for the terminal.
  std::string to_string() const;
};

/// Runs the import; throws egowam::Error (one line naming file, line/row and column) on bad
/// input, leaving nothing behind.
AriaImportSummary import_aria(const AriaImportOptions& options);

}  // namespace egowam::importers
