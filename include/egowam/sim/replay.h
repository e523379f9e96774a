#pragma once
// Videos of recorded episodes: the ego view with its 3D tracks drawn (projected with the
// episode's K and T_world_cam), and the wrist views beside it when the episode has them.
#include <cstdint>
#include <string>

#include "egowam/io/episode.h"

namespace egowam::sim {

struct ReplayOptions {
  /// Displayed height of each view in pixels (images are upscaled). Default: 256.
  int view_size = 256;
  /// Frames of track history drawn as a trail. Default: 8.
  int trail = 8;
};

/// Writes `episode` as a video to `out_path` (.mp4: MPEG-4; .avi: Motion-JPEG), atomically.
void write_replay_video(const Episode& episode, const std::string& out_path, const ReplayOptions& options = {});

/// Checks a finished video file before it is renamed into place: it must open and hold
/// `frames` frames; else (a full disk truncates what OpenCV writes, silently) throws
/// naming `name`, the output it was written for.
void check_video_frames(const std::string& video, int64_t frames, const std::string& name);

/// Reads the episode file `episode_path` and writes its video (default: beside it, .mp4).
/// Returns the path written.
std::string replay_episode(const std::string& episode_path, const std::string& out_path = "",
                           const ReplayOptions& options = {});

}  // namespace egowam::sim
