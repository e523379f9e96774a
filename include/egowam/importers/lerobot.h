#pragma once
// LeRobot datasets in and out (issue 20): `egowam import-lerobot` and `egowam export-lerobot`.
// The layouts (v2.1: one Parquet file and one MP4 per episode and camera; v3.0: many episodes
// per Parquet file and per MP4, located by index ranges and timestamps) and the mapping of
// features to egowam's episodes are docs/lerobot.md. Parquet through io/parquet.h, videos
// through io/video.h.
//
// Export writes, per frame: observation.state (per arm, left then right: x y z qx qy qz qw in
// the ego camera's frame at that frame, then the gripper closure), action (the same layout for
// the next frame's pose in this frame's camera frame: the end-effector action), the ego camera's
// world pose observation.camera_pose (x y z qx qy qz qw), observation.tracked (per arm 0/1),
// observation.joints when the episode has joints, and each camera as a video
// observation.images.<camera>; meta/ with info.json, tasks, episodes and stats (min, max,
// mean, std, count and the quantiles q01 q10 q50 q90 q99). egowam's own fields (intrinsics,
// embodiment, seed, success) go in info.json's "egowam" block.
//
// Import reads any v2.0 / v2.1 / v3.0 dataset through a map (YAML) naming which features hold
// the end-effector poses, grippers, camera pose, joints and cameras; `--map egowam` is the map
// of egowam's own export. Output: DATASET/episodes/*.h5 and manifest.json written last (a
// failed import leaves no complete-looking dataset).
#include <cstdint>
#include <string>

namespace egowam::importers {

struct LerobotExportOptions {
  std::string dataset;             // an egowam dataset folder
  std::string out;                 // the LeRobot dataset root to write
  std::string version = "v3.0";    // v3.0 | v2.1
  bool overwrite = false;
  std::string codec = "auto";      // video encoder (io/video.h WriterOptions::codec)
  int crf = 18;
  int64_t episodes_per_file = 1000;  // v3.0: episodes per Parquet data file and per video file
  std::string images = "video";    // video: MP4 per camera | parquet: PNG bytes in the data tables
};

struct LerobotImportOptions {
  std::string root;                // a LeRobot dataset root (meta/info.json)
  std::string out;                 // dataset folder
  std::string embodiment = "robot";
  std::string map = "egowam";      // "egowam" or a YAML map file
  std::string extrinsics = "identity";  // for maps with frame: base (as import-egoverse)
  bool overwrite = false;
  int compression = 4;
};

struct LerobotSummary {
  int64_t episodes = 0, frames = 0, videos = 0;  ///< videos: MP4 files written or read
  double seconds = 0;
  std::string to_string(const std::string& verb) const;
};

LerobotSummary export_lerobot(const LerobotExportOptions& options);
LerobotSummary import_lerobot(const LerobotImportOptions& options);

}  // namespace egowam::importers
