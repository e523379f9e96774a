#pragma once
// `egowam import-tracks`: attaches 3D point tracks from an external tracker to an imported
// episode (tracks/xyz_world, tracks/visible, tracks/query_t).
//
// Readers (field names as in ../shared/reference/formats.md):
//   spatracker2  one .npz: coords [T,N,3] (tracker world), extrinsics [T,4,4] world-to-camera,
//                visibs [T,N]; optional queries [N,3] rows [t, x, y]
//   track4world  trajectory_all_pointmap.npy [T,N,3] (NaN: untracked) and c2w.npy [T,4,4]
//                camera-to-world (the two files, or the folder holding them)
// Alignment of tracker frame i to an episode frame: "index" (episode frame offset + i*stride)
// or "timestamps" (a file with one t_ns per tracker frame, matched to the nearest episode
// frame within time_tolerance_s). The tracker's world frame is tied to the episode's by the
// first aligned camera ("first_frame": T_ep_trk = T_world_cam_ep[e0] * T_trk_cam[0]^-1) or
// taken as the same ("identity"). Every tracker camera is then checked against the episode's
// T_world_cam: a mismatch beyond the tolerances is an error, never a silent choice.
// Episode frames between tracker frames (stride > 1) are interpolated linearly when both
// neighbours see the point; frames outside the tracked span are marked not visible.
#include <cstdint>
#include <string>
#include <vector>

#include "egowam/core/config.h"

namespace egowam::importers {

struct TracksImportOptions {
  std::string tracker;              // "spatracker2" or "track4world"
  std::vector<std::string> files;   // see above
  std::string episode;              // the episode file (.h5) to attach to (rewritten atomically)
  std::string align = "index";      // "index" or "timestamps"
  int64_t offset = 0;               // index: episode frame of tracker frame 0
  int64_t stride = 1;               // index: episode frames per tracker frame
  std::string timestamps;           // timestamps: one t_ns per tracker frame
  double time_tolerance_s = 0.005;
  std::string world = "first_frame";  // "first_frame" or "identity"
  double max_position_error_m = 0.02;
  double max_rotation_error_deg = 1.0;

  /// Reads `import.tracks.*` from `config`; absent keys keep the defaults above.
  static TracksImportOptions from_config(const Config& config);
};

struct TracksImportSummary {
  int64_t tracker_frames = 0;
  int64_t points = 0;
  int64_t episode_frames = 0;
  int64_t episode_frames_covered = 0;  // within the tracked span
  double max_position_error_m = 0;     // camera check
  double max_rotation_error_deg = 0;
  double visible_fraction = 0;
  std::string to_string() const;
};

TracksImportSummary import_tracks(const TracksImportOptions& options);

}  // namespace egowam::importers
