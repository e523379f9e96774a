#pragma once
// 3D point tracks of an episode's scene (the input of camera-stabilised 3D flow targets),
// from the episode store's tracks/ group or from tracker outputs: SpaTrackerV2 result .npz
// and Track4World trajectory/c2w .npy pairs. Plain C++ (Eigen), no torch.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "egowam/io/episode.h"

namespace egowam::io::import {

/// Frame in which track positions are expressed.
enum class TrackFrame {
  kWorld,   ///< xyz[t] in the world frame
  kCamera,  ///< xyz[t] in the ego camera frame at t
};

/// 3D point tracks of one clip together with the ego camera that saw them.
struct PointTracks {
  int64_t num_frames = 0;
  int64_t num_points = 0;
  TrackFrame frame = TrackFrame::kWorld;
  std::vector<float> xyz;         // [T, N, 3], metres; NaN allowed where untracked
  std::vector<uint8_t> visible;   // [T, N], 1 = tracked and visible
  PoseList T_world_cam;           // [T], ego camera to world
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();  // pinhole intrinsics of the ego image
  int width = 0, height = 0;      // ego image size in pixels
  std::string source;             // where they came from, for error messages
  std::vector<uint8_t> part;      // [N] TrackPart (io/episode.h) of each point; empty: unknown

  /// Throws egowam::Error naming `source` when sizes disagree.
  void validate() const;
  /// Position of point i at frame t in its stored frame.
  Eigen::Vector3d point(int64_t t, int64_t i) const;
  /// Position of point i at frame t in the world frame.
  Eigen::Vector3d point_world(int64_t t, int64_t i) const;
  /// Position of point i at frame t in the camera frame at frame `cam_t`.
  Eigen::Vector3d point_in_camera(int64_t t, int64_t i, int64_t cam_t) const;
  /// Visible and finite.
  bool usable(int64_t t, int64_t i) const;
};

/// Tracks of an episode (tracks/xyz_world, tracks/visible; ego camera K, size, poses).
/// Throws naming `source` when the episode has no tracks or no ego camera.
PointTracks tracks_from_episode(const Episode& episode, const std::string& source);

/// SpaTrackerV2's saved result npz: coords [T,N,3] (world), extrinsics [T,4,4] (world-to-camera),
/// intrinsics [T,3,3] (frame 0 used), visibs [T,N] (bool or probability > 0.5), video
/// [T,3,H,W] or depths [T,H,W] for the image size.
PointTracks load_spatracker_npz(const std::string& path);

/// Track4World's demo outputs: trajectory_all_pointmap.npy [T,N,3] (world frame, NaN where
/// untracked) and c2w.npy [T,4,4] (camera-to-world). The files carry no intrinsics, so K and
/// the image size are given by the caller (usually the episode's ego camera).
PointTracks load_track4world(const std::string& trajectory_npy, const std::string& c2w_npy, const Eigen::Matrix3d& K,
                             int width, int height);

}  // namespace egowam::io::import
