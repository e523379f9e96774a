// `egowam export-egoverse`: egowam episodes -> EgoVerse Zarr episodes (io/import/egoverse.h,
// docs/egoverse.md), the inverse of import-egoverse.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "egoverse_common.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/io/dataset.h"
#include "egowam/io/episode_store.h"
#include "egowam/io/temporaries.h"
#include "egowam/io/zarr.h"

namespace egowam::importers {

using namespace io;  // the episode store and dataset folders it writes

using json = nlohmann::json;
using namespace egoverse;

namespace {

int64_t padded(int64_t T) { return (T + kPadMultiple - 1) / kPadMultiple * kPadMultiple; }

// Writes a [T, cols] float64 array padded with zero rows to a multiple of 100.
void write_rows(const std::string& dir, const std::string& key, std::vector<double> values, int64_t T, int64_t cols,
                const EgoverseExportOptions& o, json& features) {
  const int64_t P = padded(T);
  values.resize(static_cast<size_t>(P * cols), 0.0);
  zarr::write_array(dir, key, zarr::data_type("float64", key), {P, cols}, values.data(),
                    zarr::WriteSpec{{kPadMultiple, cols}, o.zstd_level});
  features[key] = {{"dtype", "float64"}, {"shape", {cols}}, {"names", nullptr}};
}

std::vector<double> poses7(const PoseList& poses, const std::function<geo::SE3(size_t)>& pose_at) {
  std::vector<double> out(poses.size() * 7);
  for (size_t t = 0; t < poses.size(); ++t) pose_to7(pose_at(t), &out[7 * t]);
  return out;
}

// JPEG frames of a camera, the last repeated to the padded length.
void write_images(const std::string& dir, const std::string& key, const CameraStream& cam, int64_t T,
                  const EgoverseExportOptions& o, json& features) {
  std::vector<std::string> jpegs;
  jpegs.reserve(static_cast<size_t>(padded(T)));
  const std::vector<int> params = {cv::IMWRITE_JPEG_QUALITY, o.jpeg_quality};
  const size_t frame = static_cast<size_t>(cam.width) * cam.height * 3;
  cv::Mat bgr;
  std::vector<uint8_t> buffer;
  for (int64_t t = 0; t < T; ++t) {
    const cv::Mat rgb(cam.height, cam.width, CV_8UC3, const_cast<uint8_t*>(cam.rgb.data() + static_cast<size_t>(t) * frame));
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    if (!cv::imencode(".jpg", bgr, buffer, params)) fail(dir, ": ", key, ": cannot encode frame ", t, " as JPEG");
    jpegs.emplace_back(reinterpret_cast<const char*>(buffer.data()), buffer.size());
  }
  while (static_cast<int64_t>(jpegs.size()) < padded(T)) jpegs.push_back(jpegs.back());
  zarr::write_bytes_array(dir, key, jpegs, zarr::WriteSpec{{1}, o.zstd_level});
  features[key] = {{"dtype", "jpeg"}, {"shape", {cam.height, cam.width, 3}}, {"names", {"height", "width", "channel"}}};
}

json intrinsics_json(const CameraStream& cam) {
  return {{"fx", cam.K(0, 0)}, {"fy", cam.K(1, 1)}, {"cx", cam.K(0, 2)}, {"cy", cam.K(1, 2)},
          {"width", cam.width}, {"height", cam.height}};
}

void check_export_options(const EgoverseExportOptions& o) {
  if (o.dataset.empty() || o.out.empty()) fail("export-egoverse: a dataset and --out are required");
  if (o.jpeg_quality < 1 || o.jpeg_quality > 100) fail("export-egoverse: --jpeg-quality = ", o.jpeg_quality, ", expected 1-100");
  if (o.zstd_level < 1 || o.zstd_level > 19) fail("export-egoverse: zstd level = ", o.zstd_level, ", expected 1-19");
  if (o.jobs < 0) fail("export-egoverse: --jobs = ", o.jobs, ", expected >= 0");
  if (o.gripper_open == o.gripper_closed) fail("export-egoverse: gripper_open = gripper_closed = ", o.gripper_open);
  if (!(o.hands.grip_open_m > o.hands.grip_closed_m)) fail("export-egoverse: grip_open_m must exceed grip_closed_m");
}

}  // namespace

void write_egoverse_episode(const Episode& ep, const std::string& zarr_dir, const EgoverseExportOptions& o) {
  const int64_t T = ep.length();
  if (T < 1) fail(zarr_dir, ": episode has no frames");
  auto ego_it = ep.cameras.find("ego");
  if (ego_it == ep.cameras.end()) fail(zarr_dir, ": episode has no ego camera");
  const CameraStream& ego = ego_it->second;
  const bool human = ep.meta.embodiment == "human";
  if (!human && ep.meta.embodiment != "robot")
    fail(zarr_dir, ": embodiment '", ep.meta.embodiment, "' has no EgoVerse platform (robot -> eva_bimanual, human -> aria_bimanual)");
  if (static_cast<int64_t>(ego.T_world_cam.size()) != T) fail(zarr_dir, ": ego camera has no T_world_cam per frame");
  fs::AtomicPath target(zarr_dir);
  const std::string dir = target.tmp();
  fs::ensure_dir(dir);
  json features = json::object(), intrinsics = json::object();
  const PoseList* ee[2] = {&ep.T_world_ee_left, &ep.T_world_ee_right};
  const char* sides[2] = {"left", "right"};
  const auto world_cam = [&](size_t t) { return geo::SE3::from_matrix_unchecked(ego.T_world_cam[t]); };

  write_images(dir, "images.front_1", ego, T, o, features);
  intrinsics["front_1"] = intrinsics_json(ego);
  write_rows(dir, "obs_head_pose", poses7(ego.T_world_cam, world_cam), T, 7, o, features);
  {
    std::vector<int64_t> t_ns = ep.t_ns;
    t_ns.resize(static_cast<size_t>(padded(T)), 0);
    zarr::write_array(dir, "obs_rgb_timestamps_ns", zarr::data_type("int64", "t_ns"), {padded(T)}, t_ns.data(),
                      zarr::WriteSpec{{kPadMultiple}, o.zstd_level});
    features["obs_rgb_timestamps_ns"] = {{"dtype", "int64"}, {"shape", json::array()}, {"names", nullptr}};
  }
  if (human) {
    for (int side = 0; side < 2; ++side) {
      const PoseList& poses = *ee[side];
      std::vector<double> kp(static_cast<size_t>(T * 63)), palm(static_cast<size_t>(T * 7)), wrist(static_cast<size_t>(T * 7));
      for (int64_t t = 0; t < T; ++t) {
        const size_t i = static_cast<size_t>(t);
        const geo::SE3 grasp = geo::SE3::from_matrix_unchecked(poses[i]);
        const bool tracked = ep.tracked.empty() || ep.tracked[2 * i + static_cast<size_t>(side)] != 0;
        const std::array<double, 63> k = keypoints_for_grasp(grasp, ep.gripper[2 * i + static_cast<size_t>(side)], side == 0, o.hands);
        for (int j = 0; j < 63; ++j) kp[i * 63 + static_cast<size_t>(j)] = tracked ? k[static_cast<size_t>(j)] : kFailedMarker;
        const geo::SE3 palm_pose = palm_from_grasp(grasp, o.hands);
        pose_to7(palm_pose, &palm[i * 7]);
        pose_to7(geo::SE3(grasp.R, Eigen::Vector3d(k[0], k[1], k[2])), &wrist[i * 7]);
      }
      const std::string prefix = sides[side];
      write_rows(dir, prefix + ".obs_keypoints", kp, T, 63, o, features);
      write_rows(dir, prefix + ".obs_ee_pose", palm, T, 7, o, features);
      write_rows(dir, prefix + ".obs_wrist_pose", wrist, T, 7, o, features);
    }
  } else {
    const std::array<geo::SE3, 2> T_base_cam = load_extrinsics(o.extrinsics);
    for (int side = 0; side < 2; ++side) {
      const PoseList& poses = *ee[side];
      const geo::SE3 base_cam = T_base_cam[static_cast<size_t>(side)];
      const std::vector<double> base_ee = poses7(poses, [&](size_t t) {
        return base_cam * world_cam(t).inverse() * geo::SE3::from_matrix_unchecked(poses[t]);
      });
      std::vector<double> gripper(static_cast<size_t>(T));
      for (int64_t t = 0; t < T; ++t)
        gripper[static_cast<size_t>(t)] =
            o.gripper_open + ep.gripper[static_cast<size_t>(2 * t + side)] * (o.gripper_closed - o.gripper_open);
      const std::string prefix = sides[side];
      write_rows(dir, prefix + ".obs_ee_pose", base_ee, T, 7, o, features);
      write_rows(dir, prefix + ".cmd_ee_pose", base_ee, T, 7, o, features);
      write_rows(dir, prefix + ".gripper", gripper, T, 1, o, features);
    }
    if (ep.num_joints > 0 && ep.num_joints % 2 == 0) {
      const int64_t J = ep.num_joints, half = J / 2;
      for (int side = 0; side < 2; ++side) {
        std::vector<double> q(static_cast<size_t>(T * half));
        for (int64_t t = 0; t < T; ++t)
          std::copy_n(&ep.joints_q[static_cast<size_t>(t * J + side * half)], half, &q[static_cast<size_t>(t * half)]);
        write_rows(dir, std::string(sides[side]) + ".obs_joints", q, T, half, o, features);
        write_rows(dir, std::string(sides[side]) + ".cmd_joints", q, T, half, o, features);
      }
    }
    const std::pair<const char*, const char*> wrists[2] = {{"wrist_left", "left_wrist"}, {"wrist_right", "right_wrist"}};
    for (const auto& [name, key] : wrists) {
      auto it = ep.cameras.find(name);
      if (it == ep.cameras.end()) continue;
      write_images(dir, std::string("images.") + key, it->second, T, o, features);
      intrinsics[key] = intrinsics_json(it->second);
    }
  }
  const double fps = ep.meta.fps;
  json attributes = {{"embodiment", human ? "aria_bimanual" : "eva_bimanual"},
                     {"total_frames", T},
                     {"fps", std::abs(fps - std::round(fps)) < 1e-9 ? json(static_cast<int64_t>(std::llround(fps))) : json(fps)},
                     {"task_name", ep.meta.task},
                     {"task_description", ep.meta.scene},
                     {"features", features},
                     {"intrinsics", intrinsics},
                     {"egowam", {{"exported_by", "egowam export-egoverse"},
                                 {"source", ep.meta.source},
                                 {"success", ep.meta.success},
                                 {"seed", ep.meta.seed},
                                 {"grasp_depth_m", o.hands.grasp_depth_m},
                                 {"grip_open_m", o.hands.grip_open_m},
                                 {"grip_closed_m", o.hands.grip_closed_m}}}};
  zarr::write_group(dir, attributes);
  target.commit();
}

std::string EgoverseExportSummary::to_string() const {
  std::ostringstream s;
  s << "episodes: " << episodes << " exported, " << frames << " frames";
  if (seconds > 0) s << " in " << format_duration(seconds) << " (" << frames / seconds << " frames/s)";
  s << "\n";
  return s.str();
}

EgoverseExportSummary export_egoverse(const EgoverseExportOptions& o) {
  check_export_options(o);
  fs::check_output_apart(o.out, o.dataset);
  const auto start = std::chrono::steady_clock::now();
  const Dataset dataset = Dataset::open(o.dataset);
  for (const auto& e : dataset.episodes())
    if (e.embodiment != "robot" && e.embodiment != "human")
      fail(e.path, ": embodiment '", e.embodiment, "' has no EgoVerse platform; export robot and human datasets only");
  (void)load_extrinsics(o.extrinsics);
  std::error_code ec;
  if (fs::exists(o.out) && !(fs::is_directory(o.out) && std::filesystem::is_empty(o.out, ec)) && !o.overwrite)
    fail(o.out, ": exists and is not empty; choose another folder or pass --overwrite");
  remove_stale_siblings(o.out);
  // All or nothing: the episodes go into a temporary sibling folder renamed at the end.
  fs::AtomicPath target(std::filesystem::absolute(o.out).lexically_normal().string());
  fs::ensure_dir(target.tmp());
  std::mutex mutex;
  EgoverseExportSummary summary;
  const auto& entries = dataset.episodes();
  Progress progress("export-egoverse", static_cast<int64_t>(entries.size()), "episodes");
  parallel_for(entries.size(), o.jobs, [&](size_t i) {
    const Episode ep = read_episode(entries[i].path);
    const std::string stem = std::filesystem::path(entries[i].file).stem().string();
    write_egoverse_episode(ep, fs::join(target.tmp(), stem + ".zarr"), o);
    std::lock_guard<std::mutex> lock(mutex);
    ++summary.episodes;
    summary.frames += ep.length();
    progress.tick(1, stem);
  });
  progress.finish();
  target.commit();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace egowam::importers
