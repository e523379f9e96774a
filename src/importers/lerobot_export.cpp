// `egowam export-lerobot`: egowam episodes -> a LeRobot v3.0 or v2.1 dataset
// (io/import/lerobot.h, docs/lerobot.md).
#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/geometry/quaternion.h"
#include "egowam/io/dataset.h"
#include "egowam/io/episode_store.h"
#include "egowam/importers/lerobot.h"
#include "egowam/io/parquet.h"
#include "egowam/io/temporaries.h"
#include "egowam/io/video.h"
#include "lerobot_common.h"

namespace egowam::importers {

using namespace io;  // the episode store and dataset folders it writes
namespace lerobot {

void pose_to_xyzw(const geo::SE3& pose, float* out) {
  const Eigen::Vector4d q = geo::quat_to_xyzw(pose.quat());
  for (int k = 0; k < 3; ++k) out[k] = static_cast<float>(pose.t[k]);
  for (int k = 0; k < 4; ++k) out[3 + k] = static_cast<float>(q[k]);
}

}  // namespace lerobot

using json = nlohmann::json;
using namespace lerobot;

namespace {

std::string padded(int64_t v, int width) {
  std::ostringstream s;
  s << std::setw(width) << std::setfill('0') << v;
  return s.str();
}

// Per-feature statistics over rows of `dims` values: min, max, mean, std, count and quantiles.
struct FeatureStats {
  int64_t dims = 0;
  std::vector<std::vector<double>> values;  // [dims][rows]
  explicit FeatureStats(int64_t d = 0) : dims(d), values(static_cast<size_t>(d)) {}
  void add(const float* row) {
    for (int64_t k = 0; k < dims; ++k) values[static_cast<size_t>(k)].push_back(row[k]);
  }
  json to_json(bool quantiles) const {
    json j;
    std::vector<double> mn, mx, mean, sd;
    std::map<std::string, std::vector<double>> q;
    const std::pair<const char*, double> levels[] = {{"q01", 0.01}, {"q10", 0.10}, {"q50", 0.50}, {"q90", 0.90}, {"q99", 0.99}};
    int64_t count = 0;
    for (auto v : values) {
      count = static_cast<int64_t>(v.size());
      if (v.empty()) v.push_back(0);
      double s = 0, s2 = 0;
      for (double x : v) s += x;
      const double m = s / static_cast<double>(v.size());
      for (double x : v) s2 += (x - m) * (x - m);
      mn.push_back(*std::min_element(v.begin(), v.end()));
      mx.push_back(*std::max_element(v.begin(), v.end()));
      mean.push_back(m);
      sd.push_back(std::sqrt(s2 / static_cast<double>(v.size())));
      if (quantiles) {
        std::sort(v.begin(), v.end());
        for (const auto& [name, level] : levels) {  // linear interpolation between order statistics
          const double pos = level * static_cast<double>(v.size() - 1);
          const size_t lo = static_cast<size_t>(pos), hi = std::min(lo + 1, v.size() - 1);
          q[name].push_back(v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]));
        }
      }
    }
    j = {{"min", mn}, {"max", mx}, {"mean", mean}, {"std", sd}, {"count", {count}}};
    for (const auto& [name, v] : q) j[name] = v;
    return j;
  }
};

// The per-frame numeric features of one episode.
struct Frames {
  int64_t T = 0, joints = 0;
  std::vector<float> state, action, camera_pose, tracked, joints_q, timestamp;
};

Frames frames_of(const Episode& ep, const std::string& path) {
  Frames f;
  f.T = ep.length();
  const auto& ego = ep.cameras.at("ego");
  check(static_cast<int64_t>(ego.T_world_cam.size()) == f.T, path, ": camera/ego/T_world_cam has ",
        ego.T_world_cam.size(), " poses for ", f.T, " frames");
  const PoseList* ee[2] = {&ep.T_world_ee_left, &ep.T_world_ee_right};
  f.state.resize(static_cast<size_t>(f.T * kStateDims));
  f.action.resize(f.state.size());
  f.camera_pose.resize(static_cast<size_t>(f.T * 7));
  f.tracked.resize(static_cast<size_t>(f.T * 2));
  for (int64_t t = 0; t < f.T; ++t) {
    const size_t i = static_cast<size_t>(t), next = static_cast<size_t>(std::min(t + 1, f.T - 1));
    const geo::SE3 world_cam = geo::SE3::from_matrix_unchecked(ego.T_world_cam[i]);
    const geo::SE3 cam_world = world_cam.inverse();
    pose_to_xyzw(world_cam, &f.camera_pose[i * 7]);
    for (int a = 0; a < 2; ++a) {
      float* s = &f.state[i * kStateDims + static_cast<size_t>(a * kArmDims)];
      float* act = &f.action[i * kStateDims + static_cast<size_t>(a * kArmDims)];
      pose_to_xyzw(cam_world * geo::SE3::from_matrix_unchecked((*ee[a])[i]), s);
      pose_to_xyzw(cam_world * geo::SE3::from_matrix_unchecked((*ee[a])[next]), act);
      s[7] = ep.gripper[2 * i + static_cast<size_t>(a)];
      act[7] = ep.gripper[2 * next + static_cast<size_t>(a)];
      f.tracked[2 * i + static_cast<size_t>(a)] = ep.tracked.empty() ? 1.0f : static_cast<float>(ep.tracked[2 * i + static_cast<size_t>(a)]);
    }
    f.timestamp.push_back(static_cast<float>(static_cast<double>(t) / ep.meta.fps));
  }
  if (ep.num_joints > 0) {
    f.joints = ep.num_joints;
    f.joints_q.assign(ep.joints_q.begin(), ep.joints_q.end());
  }
  return f;
}

// One RGB frame as PNG file bytes (lossless; Hugging Face's Image feature decodes it).
std::string png_of(const uint8_t* rgb, int width, int height) {
  cv::Mat bgr;
  cv::cvtColor(cv::Mat(height, width, CV_8UC3, const_cast<uint8_t*>(rgb)), bgr, cv::COLOR_RGB2BGR);
  std::vector<uint8_t> bytes;
  check(cv::imencode(".png", bgr, bytes, {cv::IMWRITE_PNG_COMPRESSION, 3}), "export-lerobot: PNG encoding failed");
  return std::string(bytes.begin(), bytes.end());
}

std::vector<std::string> arm_names() {
  std::vector<std::string> names;
  for (const char* arm : {"left", "right"})
    for (const char* k : {"x", "y", "z", "qx", "qy", "qz", "qw", "gripper"}) names.push_back(std::string(arm) + "." + k);
  return names;
}

}  // namespace

std::string LerobotSummary::to_string(const std::string& verb) const {
  std::ostringstream s;
  s << verb << ": " << episodes << " episodes, " << frames << " frames, " << videos << " videos";
  if (seconds > 0) s << " in " << format_duration(seconds) << " (" << static_cast<double>(frames) / seconds << " frames/s)";
  s << "\n";
  return s.str();
}

LerobotSummary export_lerobot(const LerobotExportOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  check(!o.dataset.empty() && !o.out.empty(), "export-lerobot: a dataset and --out are required");
  check(o.version == "v3.0" || o.version == "v2.1", "export-lerobot: --version = '", o.version, "', expected v3.0 or v2.1");
  check(o.episodes_per_file > 0, "export-lerobot: episodes per file must be positive, got ", o.episodes_per_file);
  check(o.images == "video" || o.images == "parquet", "export-lerobot: --images = '", o.images,
        "', expected video or parquet");
  const bool v3 = o.version == "v3.0", videos = o.images == "video";
  fs::check_output_apart(o.out, o.dataset);
  const Dataset dataset = Dataset::open(o.dataset);
  const auto& entries = dataset.episodes();
  check(!entries.empty(), o.dataset, ": the dataset has no episodes");
  std::error_code ec;
  if (fs::exists(o.out) && !(fs::is_directory(o.out) && std::filesystem::is_empty(o.out, ec)) && !o.overwrite)
    fail(o.out, ": exists and is not empty; choose another folder or pass --overwrite");
  remove_stale_siblings(o.out);
  fs::AtomicPath target(std::filesystem::absolute(o.out).lexically_normal().string());
  const std::string root = target.tmp();
  fs::ensure_dir(fs::join(root, "meta"));

  // The first episode fixes the layout: fps, cameras and their sizes, joints.
  const EpisodeReader first(entries.front().path, false);
  const double fps = first.meta().fps;
  std::vector<std::string> cameras = first.camera_names();
  std::map<std::string, std::pair<int, int>> sizes;
  for (const auto& c : cameras) sizes[c] = {first.height(c), first.width(c)};
  const int64_t joints = first.episode().num_joints;

  std::map<std::string, int64_t> task_index;
  std::vector<std::string> tasks;
  json episodes_meta = json::array();
  std::map<std::string, FeatureStats> stats;
  stats.emplace("observation.state", FeatureStats(kStateDims));
  stats.emplace("action", FeatureStats(kStateDims));
  LerobotSummary summary;
  int64_t global_index = 0;

  // v3.0: current data file and video files, opened per group of episodes.
  struct Pending {
    std::vector<int64_t> frame_index, episode_index, index, task;
    std::vector<float> timestamp, state, action, camera_pose, tracked, joints_q;
    std::map<std::string, std::vector<std::string>> images;  // --images parquet: PNG bytes per camera
    void clear() { *this = Pending(); }
  } rows;
  std::map<std::string, std::unique_ptr<video::Writer>> writers;
  std::map<std::string, int64_t> video_frames;  // frames in the current v3 video file per camera
  auto flush_data = [&](const std::string& path) {
    const int64_t n = static_cast<int64_t>(rows.index.size());
    parquet::Table t(n);
    t.add_float("timestamp", rows.timestamp);
    t.add_int64("frame_index", rows.frame_index);
    t.add_int64("episode_index", rows.episode_index);
    t.add_int64("index", rows.index);
    t.add_int64("task_index", rows.task);
    t.add_float_list("observation.state", rows.state, kStateDims);
    t.add_float_list("action", rows.action, kStateDims);
    t.add_float_list("observation.camera_pose", rows.camera_pose, 7);
    t.add_float_list("observation.tracked", rows.tracked, 2);
    if (joints > 0) t.add_float_list("observation.joints", rows.joints_q, joints);
    for (auto& [camera, pngs] : rows.images) t.add_image(kCameraFeature + camera, std::move(pngs));
    fs::ensure_dir(std::filesystem::path(path).parent_path().string());
    parquet::write(path, t);
    rows.clear();
  };
  auto finish_videos = [&] {
    for (auto& [camera, writer] : writers) writer->finish();
    writers.clear();
  };

  json v3_episode_rows = json::array();  // per episode: the columns of meta/episodes
  Progress progress("export-lerobot", static_cast<int64_t>(entries.size()), "episodes");
  for (size_t e = 0; e < entries.size(); ++e) {
    const Episode ep = read_episode(entries[e].path);
    const std::string& path = entries[e].path;
    check(std::abs(ep.meta.fps - fps) < 1e-9, path, ": fps ", ep.meta.fps, " differs from the first episode's ", fps,
          " (a LeRobot dataset has one fps)");
    check(ep.num_joints == joints, path, ": ", ep.num_joints, " joints, the first episode has ", joints);
    for (const auto& c : cameras) {
      auto it = ep.cameras.find(c);
      check(it != ep.cameras.end() && it->second.height == sizes[c].first && it->second.width == sizes[c].second, path,
            ": camera '", c, "' missing or of another size than in the first episode");
    }
    const Frames f = frames_of(ep, path);
    if (!task_index.count(ep.meta.task)) {
      task_index[ep.meta.task] = static_cast<int64_t>(tasks.size());
      tasks.push_back(ep.meta.task);
    }
    const int64_t ei = static_cast<int64_t>(e), chunk = ei / kChunksSize;
    const int64_t file = ei / o.episodes_per_file;  // v3: file index within chunk 0.. (one chunk of files)
    for (int64_t t = 0; t < f.T; ++t) {
      rows.timestamp.push_back(f.timestamp[static_cast<size_t>(t)]);
      rows.frame_index.push_back(t);
      rows.episode_index.push_back(ei);
      rows.index.push_back(global_index + t);
      rows.task.push_back(task_index[ep.meta.task]);
      stats.at("observation.state").add(&f.state[static_cast<size_t>(t * kStateDims)]);
      stats.at("action").add(&f.action[static_cast<size_t>(t * kStateDims)]);
    }
    rows.state.insert(rows.state.end(), f.state.begin(), f.state.end());
    rows.action.insert(rows.action.end(), f.action.begin(), f.action.end());
    rows.camera_pose.insert(rows.camera_pose.end(), f.camera_pose.begin(), f.camera_pose.end());
    rows.tracked.insert(rows.tracked.end(), f.tracked.begin(), f.tracked.end());
    rows.joints_q.insert(rows.joints_q.end(), f.joints_q.begin(), f.joints_q.end());

    json meta_row = {{"episode_index", ei}, {"tasks", {ep.meta.task}}, {"length", f.T},
                     {"dataset_from_index", global_index}, {"dataset_to_index", global_index + f.T},
                     {"data/chunk_index", 0}, {"data/file_index", file}};
    video::WriterOptions vo;
    vo.fps = fps;
    vo.codec = o.codec;
    vo.crf = o.crf;
    for (const auto& c : cameras) {
      const auto& cam = ep.cameras.at(c);
      const size_t frame = static_cast<size_t>(cam.width) * static_cast<size_t>(cam.height) * 3;
      if (!videos) {
        auto& pngs = rows.images[c];
        for (int64_t t = 0; t < f.T; ++t)
          pngs.push_back(png_of(cam.rgb.data() + static_cast<size_t>(t) * frame, cam.width, cam.height));
        continue;
      }
      const std::string key = kCameraFeature + c;
      std::string video_path;
      if (v3) {
        video_path = fs::join(root, "videos/" + key + "/chunk-000/file-" + padded(file, 3) + ".mp4");
      } else {
        video_path = fs::join(root, "videos/chunk-" + padded(chunk, 3) + "/" + key + "/episode_" + padded(ei, 6) + ".mp4");
      }
      if (!writers.count(c)) {
        fs::ensure_dir(std::filesystem::path(video_path).parent_path().string());
        writers[c] = std::make_unique<video::Writer>(video_path, cam.width, cam.height, vo);
        video_frames[c] = 0;
        ++summary.videos;
      }
      meta_row["videos/" + key + "/chunk_index"] = 0;
      meta_row["videos/" + key + "/file_index"] = file;
      meta_row["videos/" + key + "/from_timestamp"] = static_cast<double>(video_frames[c]) / fps;
      for (int64_t t = 0; t < f.T; ++t) writers[c]->add(cam.rgb.data() + static_cast<size_t>(t) * frame);
      video_frames[c] += f.T;
      meta_row["videos/" + key + "/to_timestamp"] = static_cast<double>(video_frames[c]) / fps;
    }
    v3_episode_rows.push_back(meta_row);
    episodes_meta.push_back({{"episode_index", ei}, {"tasks", {ep.meta.task}}, {"length", f.T},
                             {"egowam", {{"scene", ep.meta.scene}, {"success", ep.meta.success}, {"seed", ep.meta.seed},
                                         {"source", ep.meta.source}, {"file", entries[e].file}}}});
    global_index += f.T;
    summary.frames += f.T;
    ++summary.episodes;
    const bool last = e + 1 == entries.size();
    if (!v3) {
      flush_data(fs::join(root, "data/chunk-" + padded(chunk, 3) + "/episode_" + padded(ei, 6) + ".parquet"));
      finish_videos();
    } else if (last || (ei + 1) % o.episodes_per_file == 0) {
      flush_data(fs::join(root, "data/chunk-000/file-" + padded(file, 3) + ".parquet"));
      finish_videos();
    }
    progress.tick(1);
  }
  progress.finish();

  // meta/: features, tasks, episodes, stats.
  const std::vector<std::string> names = arm_names();
  json features = {
      {"timestamp", {{"dtype", "float32"}, {"shape", {1}}, {"names", nullptr}}},
      {"frame_index", {{"dtype", "int64"}, {"shape", {1}}, {"names", nullptr}}},
      {"episode_index", {{"dtype", "int64"}, {"shape", {1}}, {"names", nullptr}}},
      {"index", {{"dtype", "int64"}, {"shape", {1}}, {"names", nullptr}}},
      {"task_index", {{"dtype", "int64"}, {"shape", {1}}, {"names", nullptr}}},
      {"observation.state", {{"dtype", "float32"}, {"shape", {kStateDims}}, {"names", names}}},
      {"action", {{"dtype", "float32"}, {"shape", {kStateDims}}, {"names", names}}},
      {"observation.camera_pose", {{"dtype", "float32"}, {"shape", {7}}, {"names", {"x", "y", "z", "qx", "qy", "qz", "qw"}}}},
      {"observation.tracked", {{"dtype", "float32"}, {"shape", {2}}, {"names", {"left", "right"}}}},
  };
  if (joints > 0) features["observation.joints"] = {{"dtype", "float32"}, {"shape", {joints}}, {"names", nullptr}};
  json egowam_cameras = json::object();
  for (const auto& c : cameras) {
    const auto& cam = first.episode().cameras.at(c);
    if (videos) {
      features[kCameraFeature + c] = {
          {"dtype", "video"}, {"shape", {cam.height, cam.width, 3}}, {"names", {"height", "width", "channels"}},
          {"info", {{"video.fps", fps}, {"video.height", cam.height}, {"video.width", cam.width}, {"video.channels", 3},
                    {"video.codec", "h264"}, {"video.pix_fmt", "yuv420p"}, {"video.is_depth_map", false}, {"has_audio", false}}}};
    } else {
      features[kCameraFeature + c] = {
          {"dtype", "image"}, {"shape", {cam.height, cam.width, 3}}, {"names", {"height", "width", "channels"}}};
    }
    std::vector<double> K;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) K.push_back(cam.K(r, k));
    egowam_cameras[c] = {{"K", K}};
  }
  json info = {{"codebase_version", o.version},
               {"robot_type", "egowam_" + first.meta().embodiment},
               {"total_episodes", summary.episodes},
               {"total_frames", summary.frames},
               {"total_tasks", tasks.size()},
               {"chunks_size", kChunksSize},
               {"fps", fps},
               {"splits", {{"train", "0:" + std::to_string(summary.episodes)}}},
               {"features", features},
               {"egowam", {{"exported_by", "egowam export-lerobot"}, {"embodiment", first.meta().embodiment},
                           {"cameras", egowam_cameras}, {"state_layout", "per arm: x y z qx qy qz qw gripper, ego camera frame"}}}};
  json stats_json = json::object();
  for (const auto& [name, s] : stats) stats_json[name] = s.to_json(true);
  if (v3) {
    info["data_path"] = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet";
    info["video_path"] = videos ? json("videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4") : json();
    info["data_files_size_in_mb"] = 100;
    info["video_files_size_in_mb"] = 500;
    // meta/tasks.parquet and meta/episodes/chunk-000/file-000.parquet.
    {
      parquet::Table t(static_cast<int64_t>(tasks.size()));
      std::vector<int64_t> idx;
      for (size_t i = 0; i < tasks.size(); ++i) idx.push_back(static_cast<int64_t>(i));
      t.add_string("task", tasks);
      t.add_int64("task_index", idx);
      parquet::write(fs::join(root, "meta/tasks.parquet"), t);
    }
    parquet::Table t(static_cast<int64_t>(v3_episode_rows.size()));
    std::vector<std::string> keys;
    for (const auto& [k, v] : v3_episode_rows.front().items()) keys.push_back(k);
    for (const auto& k : keys) {
      if (k == "tasks") {
        std::vector<std::string> v;
        for (const auto& r : v3_episode_rows) v.push_back(r["tasks"][0].get<std::string>());
        t.add_string_list(k, v, 1);
      } else if (v3_episode_rows.front()[k].is_number_float()) {
        std::vector<double> v;
        for (const auto& r : v3_episode_rows) v.push_back(r[k].get<double>());
        t.add_double(k, v);
      } else {
        std::vector<int64_t> v;
        for (const auto& r : v3_episode_rows) v.push_back(r[k].get<int64_t>());
        t.add_int64(k, v);
      }
    }
    std::vector<int64_t> zeros(v3_episode_rows.size(), 0);
    t.add_int64("meta/episodes/chunk_index", zeros);
    t.add_int64("meta/episodes/file_index", zeros);
    fs::ensure_dir(fs::join(root, "meta/episodes/chunk-000"));
    parquet::write(fs::join(root, "meta/episodes/chunk-000/file-000.parquet"), t);
  } else {
    info["total_chunks"] = (summary.episodes + kChunksSize - 1) / kChunksSize;
    info["total_videos"] = summary.videos;
    info["data_path"] = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet";
    info["video_path"] = videos ? json("videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4") : json();
    std::string tasks_jsonl, episodes_jsonl;
    for (size_t i = 0; i < tasks.size(); ++i) tasks_jsonl += json({{"task_index", i}, {"task", tasks[i]}}).dump() + "\n";
    for (const auto& e : episodes_meta) episodes_jsonl += e.dump() + "\n";
    fs::write_text_atomic(fs::join(root, "meta/tasks.jsonl"), tasks_jsonl);
    fs::write_text_atomic(fs::join(root, "meta/episodes.jsonl"), episodes_jsonl);
  }
  info["egowam"]["episodes"] = episodes_meta;
  fs::write_text_atomic(fs::join(root, "meta/stats.json"), stats_json.dump(2) + "\n");
  fs::write_text_atomic(fs::join(root, "meta/info.json"), info.dump(2) + "\n");
  target.commit();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace egowam::importers
