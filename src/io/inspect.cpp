#include "egowam/io/inspect.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/io/dataset.h"
#include "egowam/geometry/se3.h"
#include "egowam/io/episode_store.h"

namespace egowam::io {
namespace {

std::string fixed(double value, int precision) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", precision, value);
  return buffer;
}

// Rows of cells printed with aligned columns (two spaces between, first row a header).
class Table {
 public:
  explicit Table(std::string indent = "  ") : indent_(std::move(indent)) {}
  void row(std::vector<std::string> cells) { rows_.push_back(std::move(cells)); }
  std::string str() const {
    std::vector<size_t> widths;
    for (const auto& r : rows_)
      for (size_t i = 0; i < r.size(); ++i) {
        if (widths.size() <= i) widths.push_back(0);
        widths[i] = std::max(widths[i], r[i].size());
      }
    std::ostringstream out;
    for (const auto& r : rows_) {
      std::string line = indent_;
      for (size_t i = 0; i < r.size(); ++i) {
        line += r[i];
        if (i + 1 < r.size()) line += std::string(widths[i] - r[i].size() + 2, ' ');
      }
      while (!line.empty() && line.back() == ' ') line.pop_back();
      out << line << '\n';
    }
    return out.str();
  }

 private:
  std::string indent_;
  std::vector<std::vector<std::string>> rows_;
};

// Per-axis min/max of positions.
struct Range3 {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  void add(const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  bool empty() const { return !(lo.x() <= hi.x()); }
  std::string axis(int i) const {
    if (empty()) return "-";
    return "[" + fixed(lo[i], 3) + ", " + fixed(hi[i], 3) + "]";
  }
};

// Ranges of both arms' positions in the world and in the ego camera frame at t.
struct ArmRanges {
  Range3 world[2], cam[2];
  void add(const Episode& ep) {
    const PoseList& T_world_cam = ep.cameras.at("ego").T_world_cam;
    const PoseList* arms[2] = {&ep.T_world_ee_left, &ep.T_world_ee_right};
    for (int side = 0; side < 2; ++side) {
      for (size_t t = 0; t < arms[side]->size(); ++t) {
        const Pose& T_world_ee = (*arms[side])[t];
        world[side].add(T_world_ee.topRightCorner<3, 1>());
        geo::SE3 T_cam_ee = geo::relative(geo::SE3::from_matrix_unchecked(T_world_cam[t]),
                                          geo::SE3::from_matrix_unchecked(T_world_ee));
        cam[side].add(T_cam_ee.t);
      }
    }
  }
  std::string table(bool with_world) const {
    Table table;
    table.row({"arm", "frame", "x", "y", "z"});
    const char* sides[2] = {"left", "right"};
    for (int side = 0; side < 2; ++side) {
      if (with_world) table.row({sides[side], "world", world[side].axis(0), world[side].axis(1), world[side].axis(2)});
      table.row({sides[side], "ego camera", cam[side].axis(0), cam[side].axis(1), cam[side].axis(2)});
    }
    return table.str();
  }
};

std::string success_string(int success) {
  return success == 1 ? "yes" : success == 0 ? "no" : "unknown";
}

std::string join(const std::vector<std::string>& items, const std::string& sep = ", ") {
  std::string out;
  for (const auto& item : items) out += (out.empty() ? "" : sep) + item;
  return out;
}

std::string camera_summary(const EpisodeReader& reader) {
  std::vector<std::string> items;
  for (const auto& name : reader.camera_names()) {
    std::string item = name + " " + std::to_string(reader.width(name)) + "x" + std::to_string(reader.height(name));
    if (reader.has_depth(name)) item += "+depth";
    if (reader.has_segmentation(name)) item += "+seg";
    items.push_back(item);
  }
  return join(items);
}

}  // namespace

std::string inspect_episode(const std::string& path) {
  EpisodeReader reader(path);
  const Episode& ep = reader.episode();
  const EpisodeMeta& meta = ep.meta;
  std::ostringstream out;
  out << "episode " << path << "\n";
  Table head;
  head.row({"embodiment", meta.embodiment});
  head.row({"task", meta.task.empty() ? "-" : meta.task});
  head.row({"scene", meta.scene.empty() ? "-" : meta.scene});
  head.row({"source", (meta.source.empty() ? "-" : meta.source) + (meta.seed >= 0 ? " (seed " + std::to_string(meta.seed) + ")" : "")});
  head.row({"success", success_string(meta.success)});
  const double duration_s = ep.length() / meta.fps;
  head.row({"length", std::to_string(ep.length()) + " frames at " + fixed(meta.fps, 2) + " fps = " +
                          format_duration(duration_s)});
  const double span_s = static_cast<double>(ep.t_ns.back() - ep.t_ns.front()) * 1e-9;
  head.row({"timestamps", fixed(span_s, 3) + " s from first to last frame"});
  head.row({"version", std::to_string(meta.version)});
  out << head.str();

  out << "cameras\n";
  Table cams;
  cams.row({"name", "image", "T_world_cam", "depth", "segmentation"});
  for (const auto& name : reader.camera_names()) {
    const CameraStream& cam = ep.cameras.at(name);
    std::string motion = "-";
    if (!cam.T_world_cam.empty()) {
      double moved = 0;
      for (const Pose& T : cam.T_world_cam) moved = std::max(moved, (T - cam.T_world_cam.front()).cwiseAbs().maxCoeff());
      motion = moved < 1e-9 ? "static" : "moving";
    }
    cams.row({name, std::to_string(cam.width) + "x" + std::to_string(cam.height) + "x3", motion,
              reader.has_depth(name) ? "yes" : "no", reader.has_segmentation(name) ? "yes" : "no"});
  }
  out << cams.str();

  out << "end-effector positions (m): world and ego camera frame at t\n";
  ArmRanges ranges;
  ranges.add(ep);
  out << ranges.table(true);

  Table rest("");
  auto grip_range = [&](int side) {
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    for (int64_t t = 0; t < ep.length(); ++t) {
      lo = std::min(lo, ep.gripper[t * 2 + side]);
      hi = std::max(hi, ep.gripper[t * 2 + side]);
    }
    return "[" + fixed(lo, 2) + ", " + fixed(hi, 2) + "]";
  };
  rest.row({"gripper", "left " + grip_range(0) + "  right " + grip_range(1)});
  // pose/tracked: the share of frames each arm (hand) is tracked; without it, every frame is.
  if (ep.tracked.empty()) {
    rest.row({"tracked", "every frame (no pose/tracked)"});
  } else {
    auto share = [&](int side) {
      int64_t n = 0;
      for (int64_t t = 0; t < ep.length(); ++t) n += ep.tracked[static_cast<size_t>(t * 2 + side)] ? 1 : 0;
      return fixed(100.0 * static_cast<double>(n) / static_cast<double>(std::max<int64_t>(1, ep.length())), 1) + " %";
    };
    rest.row({"tracked", "left " + share(0) + "  right " + share(1) + " of frames"});
  }
  if (ep.num_joints > 0) {
    auto [lo, hi] = std::minmax_element(ep.joints_q.begin(), ep.joints_q.end());
    rest.row({"joints", std::to_string(ep.num_joints) + " values, range [" + fixed(*lo, 3) + ", " + fixed(*hi, 3) + "]"});
  } else {
    rest.row({"joints", "-"});
  }
  if (ep.tracks) {
    size_t visible = 0;
    for (uint8_t v : ep.tracks->visible) visible += v ? 1 : 0;
    double share = ep.tracks->visible.empty() ? 0.0 : 100.0 * visible / ep.tracks->visible.size();
    rest.row({"tracks", std::to_string(ep.tracks->num_points) + " points, " + fixed(share, 1) + "% visible"});
  } else {
    rest.row({"tracks", "-"});
  }
  std::vector<std::string> missing = reader.missing_optional_keys();
  rest.row({"missing optional", missing.empty() ? "none" : join(missing)});
  out << rest.str();
  return out.str();
}

std::string inspect_dataset(const std::string& dir, const InspectOptions& options) {
  io::Dataset dataset = io::Dataset::open(dir);
  std::ostringstream out;
  out << "dataset " << dir << "\n";
  Table head;
  for (const auto& m : dataset.manifests())
    head.row({"manifest", (m.source.empty() ? "-" : m.source) + ", created " + (m.created.empty() ? "-" : m.created)});
  head.row({"episodes", std::to_string(dataset.size())});
  head.row({"frames", std::to_string(dataset.total_frames())});
  head.row({"hours", fixed(dataset.total_hours(), 4) + " (" + format_duration(dataset.total_hours() * 3600) + ")"});
  out << head.str();

  std::vector<std::string> embodiments = dataset.embodiments();
  if (embodiments.empty()) return out.str();

  // Per embodiment: counts, frames, fps, success and the first episode's cameras.
  out << "per embodiment\n";
  Table per;
  per.row({"embodiment", "episodes", "frames", "hours", "fps", "mean length", "success", "cameras"});
  std::map<std::string, ArmRanges> ranges;
  std::map<std::string, int> ranged;
  for (const auto& name : embodiments) {
    std::vector<io::EpisodeEntry> episodes = dataset.episodes_of(name);
    int64_t frames = 0;
    double seconds = 0;
    int successes = 0, known = 0;
    std::set<std::string> fps;
    for (const auto& e : episodes) {
      frames += e.length;
      seconds += e.duration_s();
      fps.insert(fixed(e.fps, e.fps == std::floor(e.fps) ? 0 : 2));
      if (e.success >= 0) ++known;
      if (e.success == 1) ++successes;
    }
    std::string cameras;
    {
      EpisodeReader first(episodes.front().path, /*read_tracks=*/false);
      cameras = camera_summary(first);
    }
    per.row({name, std::to_string(episodes.size()), std::to_string(frames), fixed(seconds / 3600.0, 4),
             join({fps.begin(), fps.end()}, "/"), fixed(static_cast<double>(frames) / episodes.size(), 1),
             known ? fixed(100.0 * successes / known, 0) + "%" : "-", cameras});
    for (size_t i = 0; i < episodes.size() && static_cast<int>(i) < options.max_pose_episodes; ++i) {
      EpisodeReader reader(episodes[i].path, /*read_tracks=*/false);
      ranges[name].add(reader.episode());
      ++ranged[name];
    }
  }
  out << per.str();

  // Counts per task and per split, one column per embodiment.
  auto count_table = [&](const char* title, auto key_of) {
    std::map<std::string, std::map<std::string, int>> counts;
    for (const auto& e : dataset.episodes()) ++counts[key_of(e)][e.embodiment];
    Table table;
    std::vector<std::string> header = {title};
    header.insert(header.end(), embodiments.begin(), embodiments.end());
    table.row(header);
    for (const auto& [key, by_embodiment] : counts) {
      std::vector<std::string> row = {key.empty() ? "-" : key};
      for (const auto& name : embodiments) {
        auto it = by_embodiment.find(name);
        row.push_back(std::to_string(it == by_embodiment.end() ? 0 : it->second));
      }
      table.row(row);
    }
    return table.str();
  };
  out << "episodes per task\n" << count_table("task", [](const io::EpisodeEntry& e) { return e.task; });
  out << "episodes per split\n" << count_table("split", [](const io::EpisodeEntry& e) { return e.split; });

  for (const auto& name : embodiments) {
    if (!ranged[name]) continue;
    out << name << " end-effector positions (m) in the ego camera frame at t, over " << ranged[name]
        << " episode" << (ranged[name] == 1 ? "" : "s") << "\n";
    out << ranges[name].table(false);
  }
  return out.str();
}

void export_frame_png(const std::string& episode_path, const std::string& camera, int64_t t,
                      const std::string& png_path) {
  // The PNG goes into an existing folder (a misspelt folder is not created).
  const std::string folder = std::filesystem::path(png_path).parent_path().string();
  if (!folder.empty() && !fs::is_directory(folder))
    fail(png_path, ": folder '", folder, "' does not exist (create it first)");
  EpisodeReader reader(episode_path, /*read_tracks=*/false);
  std::vector<uint8_t> rgb = reader.rgb(camera, t);  // [H, W, 3]
  cv::Mat image_rgb(reader.height(camera), reader.width(camera), CV_8UC3, rgb.data());
  cv::Mat image_bgr;
  cv::cvtColor(image_rgb, image_bgr, cv::COLOR_RGB2BGR);
  std::vector<uchar> png;
  if (!cv::imencode(".png", image_bgr, png)) fail(png_path, ": cannot encode PNG");
  fs::write_text_atomic(png_path, std::string(png.begin(), png.end()));
}

std::string verify(const std::string& path) {
  std::vector<std::string> files;
  if (fs::is_directory(path)) {
    const Dataset dataset = Dataset::open(path);
    for (const auto& e : dataset.episodes()) files.push_back(e.path);
  } else {
    check(fs::exists(path), path, ": no such file or dataset folder");
    files.push_back(path);
  }
  Progress progress("verify " + path, static_cast<int64_t>(files.size()), "episodes");
  std::vector<std::string> bad;
  int64_t frames = 0;
  for (const auto& file : files) {
    try {
      frames += read_episode(file).length();
    } catch (const Error& e) {
      log_warn(e.what());
      bad.push_back(std::filesystem::path(file).filename().string());
    }
    progress.tick(1, bad.empty() ? "" : std::to_string(bad.size()) + " unreadable");
  }
  progress.finish();
  if (!bad.empty()) {
    const size_t shown = std::min<size_t>(bad.size(), 5);
    std::string names;
    for (size_t i = 0; i < shown; ++i) names += (i ? ", " : "") + bad[i];
    fail(path, ": ", bad.size(), " of ", files.size(), " episode(s) cannot be read: ", names,
         bad.size() > shown ? ", ..." : "", " (the lines above name the key that failed in each)");
  }
  return "verified: " + std::to_string(files.size()) + " episode(s), " + std::to_string(frames) +
         " frames, every image read\n";
}

std::string inspect(const std::string& path, const InspectOptions& options) {
  if (fs::is_directory(path)) return inspect_dataset(path, options);
  if (!fs::exists(path)) fail(path, ": no such file or dataset folder");
  return inspect_episode(path);
}

}  // namespace egowam::io
