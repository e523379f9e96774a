#pragma once
// Plain-text summaries of an episode file or a dataset folder, for `egowam inspect`.
#include <cstdint>
#include <string>

namespace egowam::io {

/// Options of the summaries.
struct InspectOptions {
  /// Dataset summaries read the poses of at most this many episodes per embodiment for
  /// their pose ranges (0: skip pose ranges).
  int max_pose_episodes = 50;
};

/// Summary of one episode: embodiment, task, scene, length, fps, duration, cameras with
/// image size and depth/segmentation presence, pose ranges per arm in the world and in the
/// ego camera frame at each t, gripper range, joints, tracks, missing optional keys.
std::string inspect_episode(const std::string& path);

/// Summary of a dataset folder: counts per embodiment, task and split, total frames and
/// hours, and per embodiment its cameras and pose ranges (ego camera frame).
std::string inspect_dataset(const std::string& dir, const InspectOptions& options = {});

/// Writes frame `t` of camera/<camera>/rgb of an episode file as a PNG (atomically) into an
/// existing folder (a missing one is an error naming it, not created).
void export_frame_png(const std::string& episode_path, const std::string& camera, int64_t t,
                      const std::string& png_path);

/// inspect_dataset for a folder with manifest.json, else inspect_episode.
std::string inspect(const std::string& path, const InspectOptions& options = {});

/// Reads every frame of every image array (rgb, depth, segmentation) of an episode file, or of
/// each episode of a dataset folder, as training and export would, and returns one line
/// ("verified: ..."). The summaries above read no image, so a copy whose image chunks are damaged
/// passes them; this does not. Throws one line naming the unreadable episodes (each one is also
/// logged with the key and frame that failed).
std::string verify(const std::string& path);

}  // namespace egowam::io
