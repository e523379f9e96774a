#include "egowam/io/import/point_tracks.h"

#include <cmath>
#include <map>

#include "egowam/core/error.h"
#include "egowam/geometry/se3.h"
#include "egowam/io/npy.h"

namespace egowam::io::import {
namespace {

Eigen::Matrix4d matrix_at(const std::vector<double>& values, int64_t t) {
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = values[t * 16 + r * 4 + c];
  return T;
}

Eigen::Vector3d transform(const Eigen::Matrix4d& T, const Eigen::Vector3d& p) {
  return T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>();
}

const io::NpyArray& member(const std::map<std::string, io::NpyArray>& npz, const std::string& key,
                           const std::string& path) {
  auto it = npz.find(key);
  if (it == npz.end()) fail(path, ": SpaTrackerV2 result lacks key '", key, "'");
  return it->second;
}

void check_shape(const io::NpyArray& a, const std::vector<int64_t>& expected, const std::string& where) {
  bool ok = a.shape.size() == expected.size();
  for (size_t i = 0; ok && i < expected.size(); ++i) ok = expected[i] < 0 || a.shape[i] == expected[i];
  if (!ok) {
    std::string got;
    for (int64_t d : a.shape) got += std::to_string(d) + ",";
    fail(where, ": unexpected shape [", got, "]");
  }
}

}  // namespace

void PointTracks::validate() const {
  check(num_frames > 0 && num_points >= 0, source, ": tracks have ", num_frames, " frames and ", num_points, " points");
  check(xyz.size() == static_cast<size_t>(num_frames * num_points * 3), source, ": tracks xyz has ", xyz.size(),
        " values, expected ", num_frames, "x", num_points, "x3");
  check(visible.size() == static_cast<size_t>(num_frames * num_points), source, ": tracks visible has ",
        visible.size(), " values, expected ", num_frames, "x", num_points);
  check(static_cast<int64_t>(T_world_cam.size()) == num_frames, source, ": ", T_world_cam.size(),
        " camera poses for ", num_frames, " track frames");
  check(width > 0 && height > 0, source, ": ego image size ", width, "x", height, " is invalid");
}

Eigen::Vector3d PointTracks::point(int64_t t, int64_t i) const {
  const float* p = &xyz[(t * num_points + i) * 3];
  return Eigen::Vector3d(p[0], p[1], p[2]);
}

Eigen::Vector3d PointTracks::point_world(int64_t t, int64_t i) const {
  const Eigen::Vector3d p = point(t, i);
  return frame == TrackFrame::kWorld ? p : transform(T_world_cam[t], p);
}

Eigen::Vector3d PointTracks::point_in_camera(int64_t t, int64_t i, int64_t cam_t) const {
  if (frame == TrackFrame::kCamera && t == cam_t) return point(t, i);
  return transform(geo::inverse_rigid(T_world_cam[cam_t]), point_world(t, i));
}

bool PointTracks::usable(int64_t t, int64_t i) const {
  if (!visible[t * num_points + i]) return false;
  const float* p = &xyz[(t * num_points + i) * 3];
  return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
}

PointTracks tracks_from_episode(const Episode& episode, const std::string& source) {
  if (!episode.tracks) fail(source, ": episode has no tracks/ (needed for point-track targets)");
  auto cam = episode.cameras.find("ego");
  if (cam == episode.cameras.end()) fail(source, ": episode has no camera/ego (needed for point-track targets)");
  PointTracks tracks;
  tracks.source = source;
  tracks.frame = TrackFrame::kWorld;
  tracks.num_frames = episode.length();
  tracks.num_points = episode.tracks->num_points;
  tracks.xyz = episode.tracks->xyz_world;
  tracks.visible = episode.tracks->visible;
  tracks.part = episode.tracks->part;
  tracks.T_world_cam = cam->second.T_world_cam;
  tracks.K = cam->second.K;
  tracks.width = cam->second.width;
  tracks.height = cam->second.height;
  tracks.validate();
  return tracks;
}

PointTracks load_spatracker_npz(const std::string& path) {
  auto npz = io::read_npz(path);
  const io::NpyArray& coords = member(npz, "coords", path);
  check_shape(coords, {-1, -1, 3}, path + ": coords");
  const int64_t T = coords.shape[0], N = coords.shape[1];
  const io::NpyArray& extrinsics = member(npz, "extrinsics", path);
  check_shape(extrinsics, {T, 4, 4}, path + ": extrinsics");
  const io::NpyArray& intrinsics = member(npz, "intrinsics", path);
  check_shape(intrinsics, {T, 3, 3}, path + ": intrinsics");
  const io::NpyArray& visibs = member(npz, "visibs", path);
  // Visibility may carry a trailing singleton dimension.
  if (!(visibs.numel() == T * N && visibs.shape.size() >= 2 && visibs.shape[0] == T && visibs.shape[1] == N))
    check_shape(visibs, {T, N}, path + ": visibs");

  PointTracks tracks;
  tracks.source = path;
  tracks.frame = TrackFrame::kWorld;
  tracks.num_frames = T;
  tracks.num_points = N;
  tracks.xyz = coords.to_float();
  std::vector<double> vis = visibs.to_double();
  tracks.visible.resize(vis.size());
  for (size_t i = 0; i < vis.size(); ++i) tracks.visible[i] = vis[i] > 0.5;
  std::vector<double> ext = extrinsics.to_double();
  for (int64_t t = 0; t < T; ++t) tracks.T_world_cam.push_back(geo::inverse_rigid(matrix_at(ext, t)));
  std::vector<double> k = intrinsics.to_double();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) tracks.K(r, c) = k[r * 3 + c];
  if (npz.count("video")) {
    const io::NpyArray& video = npz.at("video");
    check_shape(video, {T, 3, -1, -1}, path + ": video");
    tracks.height = static_cast<int>(video.shape[2]);
    tracks.width = static_cast<int>(video.shape[3]);
  } else if (npz.count("depths")) {
    const io::NpyArray& depths = npz.at("depths");
    check_shape(depths, {T, -1, -1}, path + ": depths");
    tracks.height = static_cast<int>(depths.shape[1]);
    tracks.width = static_cast<int>(depths.shape[2]);
  } else {
    fail(path, ": SpaTrackerV2 result has neither 'video' nor 'depths' to give the image size");
  }
  tracks.validate();
  return tracks;
}

PointTracks load_track4world(const std::string& trajectory_npy, const std::string& c2w_npy, const Eigen::Matrix3d& K,
                             int width, int height) {
  io::NpyArray trajectory = io::read_npy(trajectory_npy);
  check_shape(trajectory, {-1, -1, 3}, trajectory_npy);
  const int64_t T = trajectory.shape[0], N = trajectory.shape[1];
  io::NpyArray c2w = io::read_npy(c2w_npy);
  check_shape(c2w, {T, 4, 4}, c2w_npy + " (c2w, must match the trajectory's frame count)");
  PointTracks tracks;
  tracks.source = trajectory_npy;
  tracks.frame = TrackFrame::kWorld;
  tracks.num_frames = T;
  tracks.num_points = N;
  tracks.xyz = trajectory.to_float();
  tracks.visible.resize(static_cast<size_t>(T * N));
  for (int64_t j = 0; j < T * N; ++j) {
    const float* p = &tracks.xyz[j * 3];
    tracks.visible[j] = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
  }
  std::vector<double> poses = c2w.to_double();
  for (int64_t t = 0; t < T; ++t) tracks.T_world_cam.push_back(matrix_at(poses, t));
  tracks.K = K;
  tracks.width = width;
  tracks.height = height;
  tracks.validate();
  return tracks;
}

}  // namespace egowam::io::import
