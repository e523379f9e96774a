#pragma once
// EgoVerse episodes (Zarr v3, io/zarr.h) in and out: `egowam import-egoverse` and
// `egowam export-egoverse`. The mapping of keys and frames, both ways, is docs/egoverse.md.
//
// Import, per `<hash>.zarr` episode (attributes.embodiment names the platform):
//   aria_* / mecka_* (human):  T_world_cam = obs_head_pose; hands = grasp frames
//       (geometry/grasp_frame.h) from {side}.obs_keypoints (MANO21: 0 wrist, 4 thumb tip,
//       5 index MCP, 8 index tip, 12 middle tip, 17 little MCP; palm centre = mean of the wrist
//       and the four MCPs; palm normal = (index MCP - wrist) x (little MCP - wrist) on the right
//       hand, the reverse on the left); grip from the thumb-to-fingertips distance. A frame whose
//       keypoints are not finite or hold EgoVerse's failed-estimate marker (|v| >= 1e8) is
//       stored untracked for that hand (pose/tracked).
//   eva_* (robot):  T_world_cam = obs_head_pose if present, else identity (world = camera);
//       T_world_ee = T_world_cam * inverse(T_base_cam[side]) * {side}.obs_ee_pose (arm-base
//       frame; the extrinsics give T_base_cam per arm); grippers {side}.gripper (or
//       obs_gripper / cmd_gripper) mapped linearly from [gripper_open, gripper_closed] to
//       closure [0, 1]; joints {left,right}.obs_joints; cameras front_1, left_wrist, right_wrist.
//   Both: only attributes.total_frames frames (the padded tail is dropped); t_ns from
//   obs_rgb_timestamps_ns (else frame / fps), which must increase; images JPEG-decoded
//   (optionally resized, K scaled alike); K of front_1 from --intrinsics, else
//   attributes.intrinsics.front_1, else (aria/eva) EgoVerse's Aria constant.
// Output: DATASET/episodes/<hash>.h5 written atomically one by one (several at once), an import
// record DATASET/egoverse_import.json updated after each, and manifest.json written last: a
// killed import leaves no manifest (not a dataset) and its rerun skips the episodes whose input
// and options are unchanged; changed options redo every episode.
#include <cstdint>
#include <string>
#include <vector>

#include "egowam/core/config.h"
#include "egowam/io/episode.h"

namespace egowam::importers {

/// Hand geometry shared by import and export (the defaults of import.aria).
struct EgoverseHandOptions {
  double grasp_depth_m = 0.042;  // geo::kHandGraspDepth_m
  double grip_closed_m = 0.02;   // thumb tip to mean(index, middle tip) -> closure 1
  double grip_open_m = 0.08;     // ... -> closure 0
};

struct EgoverseImportOptions {
  std::vector<std::string> inputs;  // episode folders (*.zarr) or folders holding them
  std::string out;                  // dataset folder
  bool overwrite = false;           // start again: remove what a previous import wrote
  std::string intrinsics;           // "" (from the episode, else the Aria constant), "aria", or a JSON/YAML file
  std::string extrinsics = "identity";  // "identity" or a JSON/YAML file {T_base_cam_left, T_base_cam_right}
  int jobs = 0;                     // episodes at once (0: the core count)
  int width = 0, height = 0;        // output image size (0: as stored)
  EgoverseHandOptions hands;
  double gripper_open = 0, gripper_closed = 1;  // robot gripper values meaning open / closed
  std::string robot_pose = "obs";   // obs | cmd: which EE pose of a robot episode is recorded
  int compression = 4;

  /// Reads `import.egoverse.*`; absent keys keep the defaults above.
  static EgoverseImportOptions from_config(const Config& config);
};

struct EgoverseImportSummary {
  int64_t episodes = 0, skipped = 0, human = 0, robot = 0;
  int64_t frames = 0;
  int64_t untracked_left = 0, untracked_right = 0;  // human frames with a hand not tracked
  double seconds = 0;
  std::string to_string() const;
};

/// Reads one EgoVerse episode folder into an episode (images included). Throws egowam::Error
/// naming the file and key on anything malformed or missing.
Episode read_egoverse_episode(const std::string& zarr_dir, const EgoverseImportOptions& options);

/// Runs the import (see above).
EgoverseImportSummary import_egoverse(const EgoverseImportOptions& options);

struct EgoverseExportOptions {
  std::string dataset;  // an egowam dataset folder
  std::string out;      // folder for the <episode>.zarr folders
  bool overwrite = false;
  std::string extrinsics = "identity";  // as for import: robot EE poses are written in the arm-base frames
  int jobs = 0;
  int jpeg_quality = 85;
  int zstd_level = 3;
  EgoverseHandOptions hands;
  double gripper_open = 0, gripper_closed = 1;
};

struct EgoverseExportSummary {
  int64_t episodes = 0, frames = 0;
  double seconds = 0;
  std::string to_string() const;
};

/// Writes one episode as an EgoVerse Zarr folder at `zarr_dir` (atomically).
void write_egoverse_episode(const Episode& episode, const std::string& zarr_dir, const EgoverseExportOptions& options);

/// Exports every episode of `options.dataset` (robot and human; relabel episodes are refused).
EgoverseExportSummary export_egoverse(const EgoverseExportOptions& options);

}  // namespace egowam::importers
