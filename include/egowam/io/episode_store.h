#pragma once
// HDF5 episode store: one file per episode in the layout of DESIGN.md "Episode store".
//
//   root attributes   format="egowam-episode", version, embodiment, task, scene, fps,
//                     success, seed, source
//   time/t_ns                         [T] int64
//   camera/<name>/rgb                 [T,H,W,3] uint8, one frame per chunk, deflate
//   camera/<name>/T_world_cam         [T,4,4] float64 row-major (required for "ego")
//   camera/<name>/K                   [3,3] float64
//   camera/<name>/depth               [T,H,W] float32 (optional)
//   camera/<name>/segmentation        [T,H,W] int32 (optional)
//   pose/{left,right}/T_world_ee      [T,4,4] float64 row-major, grasp frames
//   gripper                           [T,2] float32, commanded closure 0 open ... 1 closed
//   pose/tracked                      [T,2] uint8 0/1 (optional; absent = all tracked)
//   joints/q                          [T,J] float64 (optional; robot)
//   tracks/{xyz_world,visible,query_t} [T,N,3] float32, [T,N] uint8, [N] int32 (optional)
//   tracks/part             [N] uint8 (optional): 0 static scene, 1 task object, 2 the agent
//
// Every problem with a file is reported as one-line egowam::Error naming the file, the key
// and the offending value; HDF5's own error printing is switched off. A file is assembled in
// memory and written under a temporary name in one go, renamed when complete, so a full disk
// is one error naming the file and leaves nothing behind. HDF5 calls are serialised by a process-wide
// mutex, so readers may be used from several threads (one EpisodeReader per thread or shared).
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "egowam/io/episode.h"

namespace egowam::io {

/// Options of write_episode().
struct WriteOptions {
  /// Deflate level 0-9 for images, depth and segmentation (0: uncompressed).
  int compression = 4;
  /// Called after each dataset is written, with its key (progress reporting). An exception
  /// thrown here aborts the write and leaves nothing at the final path.
  std::function<void(const std::string& key)> on_dataset_written;
};

/// Writes `episode` to `path` (temporary name, renamed when complete). Validates the
/// in-memory sizes first and throws egowam::Error naming the key on a mismatch.
void write_episode(const std::string& path, const Episode& episode, const WriteOptions& options = {});

/// Options of read_episode().
struct ReadOptions {
  /// Read rgb, depth and segmentation (false: cameras carry height, width, K and T_world_cam
  /// only, which is all statistics need).
  bool images = true;
  /// Read tracks/* when present.
  bool tracks = true;
};

/// Reads and validates a whole episode.
Episode read_episode(const std::string& path, const ReadOptions& options = {});

/// Reads and validates only the root attributes; with `length` set, also the number of
/// frames (the extent of time/t_ns), without reading any array.
EpisodeMeta read_episode_meta(const std::string& path, int64_t* length = nullptr);

/// An open episode file: all small arrays (timestamps, poses, gripper, joints, tracks,
/// intrinsics) are read and validated on open; single frames of images are read on demand,
/// touching only that frame's chunk.
class EpisodeReader {
 public:
  explicit EpisodeReader(const std::string& path, bool read_tracks = true);
  ~EpisodeReader();
  EpisodeReader(EpisodeReader&&) noexcept;
  EpisodeReader& operator=(EpisodeReader&&) noexcept;

  const std::string& path() const;
  const EpisodeMeta& meta() const;
  int64_t length() const;
  /// The episode without image data: cameras carry height, width, K, T_world_cam.
  const Episode& episode() const;

  std::vector<std::string> camera_names() const;
  bool has_camera(const std::string& camera) const;
  bool has_depth(const std::string& camera) const;
  bool has_segmentation(const std::string& camera) const;
  /// Image size of a camera; throws naming the file when the camera is absent.
  int height(const std::string& camera) const;
  int width(const std::string& camera) const;

  /// Frame t of camera/<camera>/rgb into `out` (H*W*3 bytes, row-major, RGB).
  void read_rgb(const std::string& camera, int64_t t, uint8_t* out) const;
  std::vector<uint8_t> rgb(const std::string& camera, int64_t t) const;  // [H, W, 3]
  /// Frame t of camera/<camera>/depth (metres); throws when the camera has no depth.
  std::vector<float> depth(const std::string& camera, int64_t t) const;  // [H, W]
  /// Frame t of camera/<camera>/segmentation; throws when the camera has none.
  std::vector<int32_t> segmentation(const std::string& camera, int64_t t) const;  // [H, W]

  /// The whole episode, images (rgb, depth, segmentation) included when `images`.
  Episode read_all(bool images = true) const;

  /// Optional keys this file lacks (e.g. "camera/ego/depth", "joints/q", "tracks"), for summaries.
  std::vector<std::string> missing_optional_keys() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace egowam::io
