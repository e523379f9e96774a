#include "egowam/io/episode_store.h"

#include <cmath>
#include <map>
#include <optional>
#include <sstream>

#include "egowam/core/fs.h"
#include "egowam/geometry/se3.h"
#include "egowam/io/hdf5_util.h"

namespace egowam::io {
namespace {

using h5::DType;

constexpr const char* kCameraGroup = "camera";
constexpr const char* kEgo = "ego";

// ---------------------------------------------------------------------------------------
// Validation shared by writing (in-memory episode) and reading (file contents).

void check_poses(const PoseList& poses, const std::string& file, const std::string& key) {
  // Finite, last row [0 0 0 1], orthonormal rotation with det +1 (geometry's tolerance).
  for (size_t t = 0; t < poses.size(); ++t)
    geo::check_pose(poses[t], file + ": key '" + key + "' frame " + std::to_string(t));
}

void check_intrinsics(const Eigen::Matrix3d& K, const std::string& file, const std::string& key) {
  for (int i = 0; i < 9; ++i)
    if (!std::isfinite(K.data()[i])) fail(file, ": key '", key, "' has a non-finite entry ", K.data()[i]);
  if (!(K(0, 0) > 0) || !(K(1, 1) > 0))
    fail(file, ": key '", key, "' has focal lengths fx=", K(0, 0), " fy=", K(1, 1), ", expected both > 0");
}

template <typename T>
void check_finite(const std::vector<T>& values, int64_t row_size, const std::string& file, const std::string& key) {
  for (size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(static_cast<double>(values[i])))
      fail(file, ": key '", key, "' frame ", static_cast<int64_t>(i) / row_size, " has a non-finite value ", values[i]);
}

void check_timestamps(const std::vector<int64_t>& t_ns, const std::string& file) {
  for (size_t t = 1; t < t_ns.size(); ++t)
    if (t_ns[t] <= t_ns[t - 1])
      fail(file, ": key 'time/t_ns' is not strictly increasing at frame ", t, " (", t_ns[t - 1], " then ", t_ns[t], ")");
}

// pose/tracked holds 0/1 flags, [T, 2] (left, right).
void check_tracked(const std::vector<uint8_t>& tracked, const std::string& file) {
  for (size_t i = 0; i < tracked.size(); ++i)
    if (tracked[i] > 1)
      fail(file, ": key 'pose/tracked' frame ", i / 2, " (", i % 2 == 0 ? "left" : "right", ") has value ",
           static_cast<int>(tracked[i]), ", expected 0 or 1");
}

// Sizes of the in-memory episode before anything is written.
void check_size(size_t actual, size_t expected, const std::string& file, const std::string& key, const std::string& shape) {
  if (actual != expected)
    fail(file, ": episode to write: key '", key, "' has ", actual, " values, expected ", expected, " (", shape, ")");
}

void validate_for_write(const Episode& ep, const std::string& file) {
  const size_t T = ep.t_ns.size();
  if (T == 0) fail(file, ": episode to write: key 'time/t_ns' is empty");
  if (ep.meta.embodiment.empty()) fail(file, ": episode to write: attribute 'embodiment' is empty");
  check_embodiment(ep.meta.embodiment, file + ": episode to write: attribute 'embodiment'");
  if (!(ep.meta.fps > 0) || !std::isfinite(ep.meta.fps))
    fail(file, ": episode to write: attribute 'fps' = ", ep.meta.fps, ", expected > 0");
  check_timestamps(ep.t_ns, file + " (episode to write)");
  if (!ep.cameras.count(kEgo)) fail(file, ": episode to write: missing required key 'camera/ego'");
  const std::string Ts = "T=" + std::to_string(T);
  for (const auto& [name, cam] : ep.cameras) {
    std::string prefix = std::string(kCameraGroup) + "/" + name;
    if (name.empty() || name.find('/') != std::string::npos) fail(file, ": episode to write: bad camera name '", name, "'");
    if (cam.height <= 0 || cam.width <= 0)
      fail(file, ": episode to write: key '", prefix, "/rgb' has image size ", cam.height, "x", cam.width);
    const size_t hw = static_cast<size_t>(cam.height) * cam.width;
    std::string shape = Ts + ", H=" + std::to_string(cam.height) + ", W=" + std::to_string(cam.width);
    check_size(cam.rgb.size(), T * hw * 3, file, prefix + "/rgb", "[T,H,W,3] with " + shape);
    if (name == kEgo || !cam.T_world_cam.empty()) {
      check_size(cam.T_world_cam.size(), T, file, prefix + "/T_world_cam", "[T] poses with " + Ts);
      check_poses(cam.T_world_cam, file + " (episode to write)", prefix + "/T_world_cam");
    }
    check_intrinsics(cam.K, file + " (episode to write)", prefix + "/K");
    if (!cam.depth.empty()) check_size(cam.depth.size(), T * hw, file, prefix + "/depth", "[T,H,W] with " + shape);
    if (!cam.segmentation.empty())
      check_size(cam.segmentation.size(), T * hw, file, prefix + "/segmentation", "[T,H,W] with " + shape);
  }
  check_size(ep.T_world_ee_left.size(), T, file, "pose/left/T_world_ee", "[T] poses with " + Ts);
  check_size(ep.T_world_ee_right.size(), T, file, "pose/right/T_world_ee", "[T] poses with " + Ts);
  check_poses(ep.T_world_ee_left, file + " (episode to write)", "pose/left/T_world_ee");
  check_poses(ep.T_world_ee_right, file + " (episode to write)", "pose/right/T_world_ee");
  check_size(ep.gripper.size(), T * 2, file, "gripper", "[T,2] with " + Ts);
  check_finite(ep.gripper, 2, file + " (episode to write)", "gripper");
  if (!ep.tracked.empty()) {
    check_size(ep.tracked.size(), T * 2, file, "pose/tracked", "[T,2] with " + Ts + " (or empty: all tracked)");
    check_tracked(ep.tracked, file + " (episode to write)");
  }
  if (ep.num_joints < 0) fail(file, ": episode to write: num_joints = ", ep.num_joints);
  check_size(ep.joints_q.size(), T * static_cast<size_t>(ep.num_joints), file, "joints/q",
             "[T,J] with " + Ts + ", J=" + std::to_string(ep.num_joints));
  if (ep.tracks) {
    const Tracks& tr = *ep.tracks;
    const size_t N = static_cast<size_t>(tr.num_points);
    std::string shape = Ts + ", N=" + std::to_string(N);
    if (tr.num_points <= 0) fail(file, ": episode to write: key 'tracks' has num_points = ", tr.num_points);
    check_size(tr.xyz_world.size(), T * N * 3, file, "tracks/xyz_world", "[T,N,3] with " + shape);
    check_size(tr.visible.size(), T * N, file, "tracks/visible", "[T,N] with " + shape);
    check_size(tr.query_t.size(), N, file, "tracks/query_t", "[N] with " + shape);
    if (!tr.part.empty()) check_size(tr.part.size(), N, file, "tracks/part", "[N] with " + shape);
  }
}

std::vector<double> poses_to_rows(const PoseList& poses) {
  std::vector<double> rows(poses.size() * 16);  // [T, 4, 4] row-major
  for (size_t t = 0; t < poses.size(); ++t)
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) rows[t * 16 + r * 4 + c] = poses[t](r, c);
  return rows;
}

PoseList rows_to_poses(const std::vector<double>& rows) {
  PoseList poses(rows.size() / 16);
  for (size_t t = 0; t < poses.size(); ++t)
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) poses[t](r, c) = rows[t * 16 + r * 4 + c];
  return poses;
}

// Bytes of the episode's arrays, uncompressed.
size_t uncompressed_bytes(const Episode& ep) {
  size_t bytes = ep.t_ns.size() * 8 + ep.gripper.size() * 4 + ep.tracked.size() + ep.joints_q.size() * 8 +
                 (ep.T_world_ee_left.size() + ep.T_world_ee_right.size()) * 128;
  for (const auto& [name, cam] : ep.cameras)
    bytes += cam.rgb.size() + 4 * (cam.depth.size() + cam.segmentation.size()) + cam.T_world_cam.size() * 128;
  if (ep.tracks) bytes += ep.tracks->xyz_world.size() * 4 + ep.tracks->visible.size() + ep.tracks->query_t.size() * 4;
  return bytes;
}

}  // namespace

// -----------------------------------------------------------------------------------------
// Writing

void write_episode(const std::string& path, const Episode& ep, const WriteOptions& options) {
  validate_for_write(ep, path);
  // The images' deflate runs here, on every core and outside the HDF5 lock, so that episodes
  // written from several threads compress in parallel (HDF5's own filter would run under it).
  std::map<std::string, std::vector<std::vector<uint8_t>>> rgb_chunks;
  if (options.compression > 0)
    for (const auto& [name, cam] : ep.cameras)
      rgb_chunks[name] = h5::deflate_frames(cam.rgb.data(), static_cast<size_t>(cam.height) * cam.width * 3,
                                            ep.t_ns.size(), options.compression);
  h5::quiet();
  std::lock_guard<std::recursive_mutex> lock(h5::mutex());
  {
    // Built in memory and written in one go: a full disk is one error from save().
    std::optional<h5::MemoryFile> file_holder;
    try {
      file_holder.emplace(path, uncompressed_bytes(ep));
    } catch (const H5::Exception& e) {
      h5::rethrow(path, "cannot create episode file", e);
    }
    H5::H5File& file = file_holder->file();
    std::string key = "attributes";
    auto done = [&](const std::string& k) {
      if (options.on_dataset_written) options.on_dataset_written(k);
    };
    try {
      h5::write_attr(file, "format", std::string(kEpisodeFormat));
      h5::write_attr(file, "version", static_cast<int64_t>(ep.meta.version));
      h5::write_attr(file, "embodiment", ep.meta.embodiment);
      h5::write_attr(file, "task", ep.meta.task);
      h5::write_attr(file, "scene", ep.meta.scene);
      h5::write_attr(file, "fps", ep.meta.fps);
      h5::write_attr(file, "success", static_cast<int64_t>(ep.meta.success));
      h5::write_attr(file, "seed", ep.meta.seed);
      h5::write_attr(file, "source", ep.meta.source);

      const hsize_t T = ep.t_ns.size();
      key = "time/t_ns";
      h5::write(file, key, {T}, ep.t_ns.data());
      done(key);

      for (const auto& [name, cam] : ep.cameras) {
        const std::string prefix = std::string(kCameraGroup) + "/" + name;
        const hsize_t H = cam.height, W = cam.width;
        key = prefix + "/rgb";
        if (options.compression > 0 && T > 0)
          h5::write_deflated_frames(file, key, h5::DType::kU8, {T, H, W, 3}, options.compression, rgb_chunks.at(name));
        else
          h5::write(file, key, {T, H, W, 3}, cam.rgb.data(), {1, H, W, 3}, options.compression);
        done(key);
        if (!cam.T_world_cam.empty()) {
          key = prefix + "/T_world_cam";
          std::vector<double> rows = poses_to_rows(cam.T_world_cam);  // [T, 4, 4]
          h5::write(file, key, {T, 4, 4}, rows.data());
          done(key);
        }
        key = prefix + "/K";
        Eigen::Matrix<double, 3, 3, Eigen::RowMajor> K = cam.K;
        h5::write(file, key, {3, 3}, K.data());
        done(key);
        if (!cam.depth.empty()) {
          key = prefix + "/depth";
          h5::write(file, key, {T, H, W}, cam.depth.data(), {1, H, W}, options.compression, /*shuffle=*/true);
          done(key);
        }
        if (!cam.segmentation.empty()) {
          key = prefix + "/segmentation";
          h5::write(file, key, {T, H, W}, cam.segmentation.data(), {1, H, W}, options.compression, /*shuffle=*/true);
          done(key);
        }
      }

      for (const auto& [side, poses] : {std::pair<const char*, const PoseList*>{"left", &ep.T_world_ee_left},
                                        std::pair<const char*, const PoseList*>{"right", &ep.T_world_ee_right}}) {
        key = std::string("pose/") + side + "/T_world_ee";
        std::vector<double> rows = poses_to_rows(*poses);  // [T, 4, 4]
        h5::write(file, key, {T, 4, 4}, rows.data());
        done(key);
      }
      key = "gripper";
      h5::write(file, key, {T, 2}, ep.gripper.data());
      done(key);
      if (!ep.tracked.empty()) {
        key = "pose/tracked";
        h5::write(file, key, {T, 2}, ep.tracked.data());
        done(key);
      }
      if (ep.num_joints > 0) {
        key = "joints/q";
        h5::write(file, key, {T, static_cast<hsize_t>(ep.num_joints)}, ep.joints_q.data());
        done(key);
      }
      if (ep.tracks) {
        const hsize_t N = ep.tracks->num_points;
        key = "tracks/xyz_world";
        h5::write(file, key, {T, N, 3}, ep.tracks->xyz_world.data());
        done(key);
        key = "tracks/visible";
        h5::write(file, key, {T, N}, ep.tracks->visible.data());
        done(key);
        key = "tracks/query_t";
        h5::write(file, key, {N}, ep.tracks->query_t.data());
        done(key);
        if (!ep.tracks->part.empty()) {
          key = "tracks/part";
          h5::write(file, key, {N}, ep.tracks->part.data());
          done(key);
        }
      }
      key = "file image";
      file_holder->save(path);
    } catch (const H5::Exception& e) {
      h5::rethrow(path, "cannot write key '" + key + "'", e);
    }
  }
}

// -----------------------------------------------------------------------------------------
// Reading

namespace {
struct CameraHandles {
  H5::DataSet rgb, depth, segmentation;
  bool has_depth = false, has_segmentation = false;
  int height = 0, width = 0;
};
}  // namespace

struct EpisodeReader::Impl {
  std::string path;
  H5::H5File file;
  Episode ep;  // without image data
  std::map<std::string, CameraHandles> cameras;
  std::vector<std::string> missing;

  void open(bool read_tracks);
  const CameraHandles& camera(const std::string& name) const;
  void check_frame(const std::string& key, int64_t t) const;

  // A [T, ...] dataset: dtype and trailing dims checked, then its length against time/t_ns.
  H5::DataSet open_series(const std::string& key, DType dtype, std::vector<int64_t> trailing,
                          std::vector<hsize_t>* dims = nullptr) const {
    std::vector<int64_t> expected = {ep.length()};
    expected.insert(expected.end(), trailing.begin(), trailing.end());
    return h5::open_checked(file, path, key, dtype, expected, dims, "time/t_ns");
  }
  PoseList read_poses(const std::string& key) const {
    H5::DataSet ds = open_series(key, DType::kF64, {4, 4});
    PoseList poses = rows_to_poses(h5::read_all<double>(ds, path, key));
    check_poses(poses, path, key);
    return poses;
  }
};

namespace {
EpisodeMeta read_meta(const H5::H5File& file, const std::string& path) {
  EpisodeMeta meta;
  if (!h5::has_attr(file, "format")) fail(path, ": not an egowam episode (root attribute 'format' is missing)");
  std::string format = h5::read_attr_string(file, path, "format");
  if (format != kEpisodeFormat)
    fail(path, ": not an egowam episode (attribute 'format' = '", format, "', expected '", kEpisodeFormat, "')");
  double version = h5::read_attr_double(file, path, "version");
  if (version != std::floor(version) || version < 1 || version > kEpisodeVersion)
    fail(path, ": attribute 'version' = ", version, ", this build reads versions 1..", kEpisodeVersion);
  meta.version = static_cast<int>(version);
  meta.embodiment = h5::read_attr_string(file, path, "embodiment");
  if (meta.embodiment.empty()) fail(path, ": attribute 'embodiment' is empty");
  check_embodiment(meta.embodiment, path + ": attribute 'embodiment'");
  meta.fps = h5::read_attr_double(file, path, "fps");
  if (!(meta.fps > 0) || !std::isfinite(meta.fps)) fail(path, ": attribute 'fps' = ", meta.fps, ", expected > 0");
  if (h5::has_attr(file, "task")) meta.task = h5::read_attr_string(file, path, "task");
  if (h5::has_attr(file, "scene")) meta.scene = h5::read_attr_string(file, path, "scene");
  if (h5::has_attr(file, "source")) meta.source = h5::read_attr_string(file, path, "source");
  if (h5::has_attr(file, "seed")) meta.seed = static_cast<int64_t>(h5::read_attr_double(file, path, "seed"));
  if (h5::has_attr(file, "success")) {
    double success = h5::read_attr_double(file, path, "success");
    if (success != 1 && success != 0 && success != -1)
      fail(path, ": attribute 'success' = ", success, ", expected 1, 0 or -1");
    meta.success = static_cast<int>(success);
  }
  return meta;
}
}  // namespace

void EpisodeReader::Impl::open(bool read_tracks) {
  if (!fs::exists(path)) fail(path, ": no such file");
  if (fs::is_directory(path)) fail(path, ": is a directory, expected an episode file (.h5)");
  h5::check_readable(path);
  try {
    if (!H5::H5File::isHdf5(path)) fail(path, ": not an HDF5 file (expected an egowam episode)");
    file.openFile(path, H5F_ACC_RDONLY);
  } catch (const H5::Exception& e) {
    h5::rethrow(path, "cannot open HDF5 file (corrupt or truncated?)", e);
  }
  try {
    ep.meta = read_meta(file, path);

    // Timestamps define T.
    H5::DataSet t_ds = h5::open_checked(file, path, "time/t_ns", DType::kI64, {-1});
    ep.t_ns = h5::read_all<int64_t>(t_ds, path, "time/t_ns");
    if (ep.t_ns.empty()) fail(path, ": key 'time/t_ns' is empty");
    check_timestamps(ep.t_ns, path);
    const int64_t T = ep.length();

    // Cameras: every group under camera/; ego is required.
    if (!h5::exists(file, std::string(kCameraGroup) + "/" + kEgo)) fail(path, ": missing required key 'camera/ego'");
    H5::Group camera_group = file.openGroup(kCameraGroup);
    for (hsize_t i = 0; i < camera_group.getNumObjs(); ++i) {
      std::string name = camera_group.getObjnameByIdx(i);
      if (camera_group.childObjType(name) != H5O_TYPE_GROUP) continue;
      const std::string prefix = std::string(kCameraGroup) + "/" + name;
      CameraHandles handles;
      std::vector<hsize_t> dims;
      handles.rgb = open_series(prefix + "/rgb", DType::kU8, {-1, -1, 3}, &dims);
      handles.height = static_cast<int>(dims[1]);
      handles.width = static_cast<int>(dims[2]);
      if (handles.height == 0 || handles.width == 0)
        fail(path, ": key '", prefix, "/rgb' has shape ", h5::shape_string(dims), " (empty images)");
      CameraStream stream;
      stream.height = handles.height;
      stream.width = handles.width;
      const std::string k_key = prefix + "/K";
      H5::DataSet k_ds = h5::open_checked(file, path, k_key, DType::kF64, {3, 3});
      std::vector<double> k_rows = h5::read_all<double>(k_ds, path, k_key);  // [3, 3] row-major
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) stream.K(r, c) = k_rows[r * 3 + c];
      check_intrinsics(stream.K, path, k_key);
      const std::string pose_key = prefix + "/T_world_cam";
      if (name == kEgo || h5::exists(file, pose_key)) stream.T_world_cam = read_poses(pose_key);
      const int64_t H = handles.height, W = handles.width;
      if (h5::exists(file, prefix + "/depth")) {
        handles.depth = open_series(prefix + "/depth", DType::kF32, {H, W});
        handles.has_depth = true;
      } else {
        missing.push_back(prefix + "/depth");
      }
      if (h5::exists(file, prefix + "/segmentation")) {
        handles.segmentation = open_series(prefix + "/segmentation", DType::kI32, {H, W});
        handles.has_segmentation = true;
      } else {
        missing.push_back(prefix + "/segmentation");
      }
      cameras[name] = handles;
      ep.cameras[name] = std::move(stream);
    }
    for (const char* wrist : {"wrist_left", "wrist_right"})
      if (!cameras.count(wrist)) missing.push_back(std::string(kCameraGroup) + "/" + wrist);

    ep.T_world_ee_left = read_poses("pose/left/T_world_ee");
    ep.T_world_ee_right = read_poses("pose/right/T_world_ee");
    H5::DataSet g_ds = open_series("gripper", DType::kF32, {2});
    ep.gripper = h5::read_all<float>(g_ds, path, "gripper");
    check_finite(ep.gripper, 2, path, "gripper");
    // Optional (files before the tracked mask have none: every arm or hand tracked).
    if (h5::exists(file, "pose/tracked")) {
      H5::DataSet m_ds = open_series("pose/tracked", DType::kU8, {2});
      ep.tracked = h5::read_all<uint8_t>(m_ds, path, "pose/tracked");
      check_tracked(ep.tracked, path);
    } else {
      missing.push_back("pose/tracked");
    }

    if (h5::exists(file, "joints/q")) {
      std::vector<hsize_t> dims;
      H5::DataSet q_ds = open_series("joints/q", DType::kF64, {-1}, &dims);
      ep.num_joints = static_cast<int>(dims[1]);
      ep.joints_q = h5::read_all<double>(q_ds, path, "joints/q");
      check_finite(ep.joints_q, std::max(ep.num_joints, 1), path, "joints/q");
    } else {
      missing.push_back("joints/q");
    }

    if (h5::exists(file, "tracks")) {
      std::vector<hsize_t> dims;
      H5::DataSet xyz_ds = open_series("tracks/xyz_world", DType::kF32, {-1, 3}, &dims);
      const int64_t N = static_cast<int64_t>(dims[1]);
      H5::DataSet vis_ds = open_series("tracks/visible", DType::kU8, {N});
      H5::DataSet q_ds = h5::open_checked(file, path, "tracks/query_t", DType::kI32, {N});
      if (read_tracks) {
        Tracks tracks;
        tracks.num_points = static_cast<int>(N);
        tracks.xyz_world = h5::read_all<float>(xyz_ds, path, "tracks/xyz_world");
        tracks.visible = h5::read_all<uint8_t>(vis_ds, path, "tracks/visible");
        tracks.query_t = h5::read_all<int32_t>(q_ds, path, "tracks/query_t");
        for (size_t n = 0; n < tracks.query_t.size(); ++n)
          if (tracks.query_t[n] < 0 || tracks.query_t[n] >= T)
            fail(path, ": key 'tracks/query_t' point ", n, " has frame ", tracks.query_t[n], ", expected 0..", T - 1);
        if (h5::exists(file, "tracks/part")) {
          H5::DataSet part_ds = h5::open_checked(file, path, "tracks/part", DType::kU8, {N});
          tracks.part = h5::read_all<uint8_t>(part_ds, path, "tracks/part");
          for (size_t n = 0; n < tracks.part.size(); ++n)
            if (tracks.part[n] > static_cast<uint8_t>(TrackPart::kAgent))
              fail(path, ": key 'tracks/part' point ", n, " has part ", int(tracks.part[n]),
                   ", expected 0 (static), 1 (object) or 2 (agent)");
        }
        ep.tracks = std::move(tracks);
      }
    } else {
      missing.push_back("tracks");
    }
  } catch (const H5::Exception& e) {
    h5::rethrow(path, "cannot read episode (corrupt or truncated file?)", e);
  }
}

const CameraHandles& EpisodeReader::Impl::camera(const std::string& name) const {
  auto it = cameras.find(name);
  if (it == cameras.end()) {
    std::string known;
    for (const auto& [n, c] : cameras) known += (known.empty() ? "" : ", ") + n;
    fail(path, ": no camera '", name, "' (key 'camera/", name, "'); cameras: ", known);
  }
  return it->second;
}

void EpisodeReader::Impl::check_frame(const std::string& key, int64_t t) const {
  if (t < 0 || t >= ep.length()) fail(path, ": key '", key, "' frame ", t, " out of range 0..", ep.length() - 1);
}

namespace {
// Reads frame t of a [T, H, W(, C)] dataset through a hyperslab: only that frame's chunk.
void read_frame(const H5::DataSet& ds, const std::string& file, const std::string& key, int64_t t, DType dtype,
                void* out) {
  try {
    std::vector<hsize_t> dims = h5::dims_of(ds);
    std::vector<hsize_t> start(dims.size(), 0), count = dims;
    start[0] = static_cast<hsize_t>(t);
    count[0] = 1;
    H5::DataSpace file_space = ds.getSpace();
    file_space.selectHyperslab(H5S_SELECT_SET, count.data(), start.data());
    H5::DataSpace mem_space(static_cast<int>(count.size()), count.data());
    ds.read(out, h5::mem_type(dtype), mem_space, file_space);
  } catch (const H5::Exception& e) {
    h5::rethrow(file, "cannot read key '" + key + "' frame " + std::to_string(t) + " (corrupt or truncated file?)", e);
  }
}
}  // namespace

EpisodeReader::EpisodeReader(const std::string& path, bool read_tracks) : impl_(std::make_unique<Impl>()) {
  h5::quiet();
  std::lock_guard<std::recursive_mutex> lock(h5::mutex());
  impl_->path = path;
  try {
    impl_->open(read_tracks);
  } catch (...) {
    impl_.reset();  // close HDF5 handles under the lock
    throw;
  }
}

EpisodeReader::~EpisodeReader() {
  std::lock_guard<std::recursive_mutex> lock(h5::mutex());
  impl_.reset();
}
EpisodeReader::EpisodeReader(EpisodeReader&&) noexcept = default;
EpisodeReader& EpisodeReader::operator=(EpisodeReader&& other) noexcept {
  std::lock_guard<std::recursive_mutex> lock(h5::mutex());
  impl_ = std::move(other.impl_);
  return *this;
}

const std::string& EpisodeReader::path() const { return impl_->path; }
const EpisodeMeta& EpisodeReader::meta() const { return impl_->ep.meta; }
int64_t EpisodeReader::length() const { return impl_->ep.length(); }
const Episode& EpisodeReader::episode() const { return impl_->ep; }

std::vector<std::string> EpisodeReader::camera_names() const {
  std::vector<std::string> names;
  for (const auto& [name, c] : impl_->cameras) names.push_back(name);
  return names;
}
bool EpisodeReader::has_camera(const std::string& camera) const { return impl_->cameras.count(camera) > 0; }
bool EpisodeReader::has_depth(const std::string& camera) const { return impl_->camera(camera).has_depth; }
bool EpisodeReader::has_segmentation(const std::string& camera) const {
  return impl_->camera(camera).has_segmentation;
}
int EpisodeReader::height(const std::string& camera) const { return impl_->camera(camera).height; }
int EpisodeReader::width(const std::string& camera) const { return impl_->camera(camera).width; }

void EpisodeReader::read_rgb(const std::string& camera, int64_t t, uint8_t* out) const {
  std::lock_guard<std::recursive_mutex> lock(h5::mutex());
  const CameraHandles& cam = impl_->camera(camera);
  std::string key = std::string(kCameraGroup) + "/" + camera + "/rgb";
  impl_->check_frame(key, t);
  read_frame(cam.rgb, impl_->path, key, t, DType::kU8, out);
}

std::vector<uint8_t> EpisodeReader::rgb(const std::string& camera, int64_t t) const {
  const CameraHandles& cam = impl_->camera(camera);
  std::vector<uint8_t> image(static_cast<size_t>(cam.height) * cam.width * 3);  // [H, W, 3]
  read_rgb(camera, t, image.data());
  return image;
}

std::vector<float> EpisodeReader::depth(const std::string& camera, int64_t t) const {
  std::lock_guard<std::recursive_mutex> lock(h5::mutex());
  const CameraHandles& cam = impl_->camera(camera);
  std::string key = std::string(kCameraGroup) + "/" + camera + "/depth";
  if (!cam.has_depth) fail(impl_->path, ": missing key '", key, "'");
  impl_->check_frame(key, t);
  std::vector<float> image(static_cast<size_t>(cam.height) * cam.width);  // [H, W]
  read_frame(cam.depth, impl_->path, key, t, DType::kF32, image.data());
  return image;
}

std::vector<int32_t> EpisodeReader::segmentation(const std::string& camera, int64_t t) const {
  std::lock_guard<std::recursive_mutex> lock(h5::mutex());
  const CameraHandles& cam = impl_->camera(camera);
  std::string key = std::string(kCameraGroup) + "/" + camera + "/segmentation";
  if (!cam.has_segmentation) fail(impl_->path, ": missing key '", key, "'");
  impl_->check_frame(key, t);
  std::vector<int32_t> image(static_cast<size_t>(cam.height) * cam.width);  // [H, W]
  read_frame(cam.segmentation, impl_->path, key, t, DType::kI32, image.data());
  return image;
}

std::vector<std::string> EpisodeReader::missing_optional_keys() const { return impl_->missing; }

Episode EpisodeReader::read_all(bool images) const {
  std::lock_guard<std::recursive_mutex> lock(h5::mutex());
  Episode ep = impl_->ep;
  if (!images) return ep;
  for (auto& [name, stream] : ep.cameras) {
    const CameraHandles& cam = impl_->cameras.at(name);
    const std::string prefix = std::string(kCameraGroup) + "/" + name;
    stream.rgb = h5::read_all<uint8_t>(cam.rgb, impl_->path, prefix + "/rgb");
    if (cam.has_depth) stream.depth = h5::read_all<float>(cam.depth, impl_->path, prefix + "/depth");
    if (cam.has_segmentation)
      stream.segmentation = h5::read_all<int32_t>(cam.segmentation, impl_->path, prefix + "/segmentation");
  }
  return ep;
}

Episode read_episode(const std::string& path, const ReadOptions& options) {
  EpisodeReader reader(path, options.tracks);
  return reader.read_all(options.images);
}

EpisodeMeta read_episode_meta(const std::string& path, int64_t* length) {
  h5::quiet();
  std::lock_guard<std::recursive_mutex> lock(h5::mutex());
  if (!fs::exists(path)) fail(path, ": no such file");
  if (fs::is_directory(path)) fail(path, ": is a directory, expected an episode file (.h5)");
  h5::check_readable(path);
  try {
    if (!H5::H5File::isHdf5(path)) fail(path, ": not an HDF5 file (expected an egowam episode)");
    H5::H5File file(path, H5F_ACC_RDONLY);
    EpisodeMeta meta = read_meta(file, path);
    if (length) {
      std::vector<hsize_t> dims;
      h5::open_checked(file, path, "time/t_ns", DType::kI64, {-1}, &dims);
      *length = static_cast<int64_t>(dims[0]);
    }
    return meta;
  } catch (const H5::Exception& e) {
    h5::rethrow(path, "cannot open HDF5 file (corrupt or truncated?)", e);
  }
}

}  // namespace egowam::io

namespace egowam {
void check_embodiment(const std::string& name, const std::string& where) {
  for (const std::string& known : known_embodiments())
    if (name == known) return;
  std::string list;
  for (const std::string& known : known_embodiments()) list += (list.empty() ? "" : ", ") + known;
  fail(where, " = '", name, "', expected one of ", list);
}
}  // namespace egowam
