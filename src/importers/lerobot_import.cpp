// `egowam import-lerobot`: a LeRobot v2.0 / v2.1 / v3.0 dataset -> egowam episodes, through a
// map of which features hold what (io/import/lerobot.h, docs/lerobot.md).
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <regex>
#include <set>

#include "egoverse_common.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/geometry/quaternion.h"
#include "egowam/io/dataset.h"
#include "egowam/importers/lerobot.h"
#include "egowam/importers/robot_import.h"
#include "egowam/io/parquet.h"
#include "egowam/io/video.h"
#include "lerobot_common.h"

namespace egowam::importers {

using namespace io;  // the episode store and dataset folders it writes
namespace lerobot {

geo::SE3 pose_from_quat(const double* v, const std::string& order, const std::string& where) {
  for (int k = 0; k < 7; ++k) check(std::isfinite(v[k]), where, ": value ", k, " is ", v[k]);
  const Eigen::Vector4d q(v[3], v[4], v[5], v[6]);
  const Eigen::Quaterniond r = order == "xyzw" ? geo::quat_from_xyzw(q, where) : geo::quat_from_wxyz(q, where);
  return geo::SE3(r, Eigen::Vector3d(v[0], v[1], v[2]));
}

geo::SE3 pose_from_rpy(const double* v, const std::string& where) {
  for (int k = 0; k < 6; ++k) check(std::isfinite(v[k]), where, ": value ", k, " is ", v[k]);
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(v[5], Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(v[4], Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(v[3], Eigen::Vector3d::UnitX())).toRotationMatrix();
  return geo::SE3(R, Eigen::Vector3d(v[0], v[1], v[2]));
}

}  // namespace lerobot

using json = nlohmann::json;
using namespace lerobot;

namespace {

// One slice of a per-frame feature: `feature`[offset .. offset + size).
struct Slice {
  std::string feature;
  int64_t offset = 0;
  std::string format;  // poses: xyz_quat_xyzw | xyz_quat_wxyz | xyz_rpy
};

// An arm whose pose comes from forward kinematics of the map's model: its joint angles are
// `joints` (count = names) of a feature, in the order of the model's joints `names`.
struct Fk {
  Slice joints;
  std::vector<std::string> names;
  std::string ee;  // a site, else a body, of the model
  Eigen::Vector3d ee_offset = Eigen::Vector3d::Zero();
};

struct Map {
  std::string frame = "camera";  // camera | world | base
  std::optional<Slice> camera_pose, tracked, joints;
  std::optional<Slice> pose[2], gripper[2];
  std::optional<Fk> fk[2];
  std::string model;             // MJCF or URDF for the arms' fk (resolved against the map's folder)
  double gripper_open = 0, gripper_closed = 1;
  std::map<std::string, std::string> cameras;  // egowam camera -> LeRobot feature
  std::map<std::string, std::array<double, 4>> intrinsics;  // camera -> fx fy cx cy
  bool wrists_optional = false;  // the egowam map: wrist cameras only where the dataset has them
  std::string source;
};

Map egowam_map() {
  Map m;
  m.source = "the egowam map";
  m.camera_pose = Slice{"observation.camera_pose", 0, "xyz_quat_xyzw"};
  m.tracked = Slice{"observation.tracked", 0, ""};
  m.joints = Slice{"observation.joints", 0, ""};
  for (int a = 0; a < 2; ++a) {
    m.pose[a] = Slice{"observation.state", a * kArmDims, "xyz_quat_xyzw"};
    m.gripper[a] = Slice{"observation.state", a * kArmDims + 7, ""};
  }
  for (const char* c : {"ego", "wrist_left", "wrist_right"}) m.cameras[c] = std::string(kCameraFeature) + c;
  m.wrists_optional = true;
  return m;
}

Map load_map(const std::string& spec) {
  if (spec == "egowam") return egowam_map();
  YAML::Node y;
  try {
    y = YAML::LoadFile(spec);
  } catch (const YAML::Exception& e) {
    fail(spec, ": cannot read the LeRobot map: ", e.msg);
  }
  check(y.IsMap(), spec, ": a LeRobot map must be a YAML mapping");
  Map m;
  m.source = spec;
  auto slice = [&](const YAML::Node& n, const std::string& key, bool pose) -> std::optional<Slice> {
    if (!n) return std::nullopt;
    check(n.IsMap() && static_cast<bool>(n["feature"]), spec, ": ", key, " must be {feature: NAME, offset: N", pose ? ", format: F}" : "}");
    Slice s;
    try {
      s.feature = n["feature"].as<std::string>();
      s.offset = n["offset"] ? n["offset"].as<int64_t>() : 0;
      s.format = pose ? (n["format"] ? n["format"].as<std::string>() : "xyz_quat_xyzw") : "";
    } catch (const YAML::Exception& e) {
      fail(spec, ": ", key, ": ", e.msg);
    }
    check(s.offset >= 0, spec, ": ", key, ".offset = ", s.offset, " must be >= 0");
    check(!pose || s.format == "xyz_quat_xyzw" || s.format == "xyz_quat_wxyz" || s.format == "xyz_rpy", spec, ": ", key,
          ".format = '", s.format, "', expected xyz_quat_xyzw, xyz_quat_wxyz or xyz_rpy");
    return s;
  };
  for (const auto& kv : y) {
    const std::string k = kv.first.as<std::string>();
    check(k == "frame" || k == "camera_pose" || k == "tracked" || k == "joints" || k == "arms" || k == "gripper" ||
              k == "cameras" || k == "intrinsics" || k == "model",
          spec, ": unknown key '", k,
          "' (known: frame, camera_pose, arms, gripper, tracked, joints, cameras, intrinsics, model)");
  }
  if (y["frame"]) m.frame = y["frame"].as<std::string>();
  check(m.frame == "camera" || m.frame == "world" || m.frame == "base", spec, ": frame = '", m.frame,
        "', expected camera, world or base");
  m.camera_pose = slice(y["camera_pose"], "camera_pose", true);
  m.tracked = slice(y["tracked"], "tracked", false);
  m.joints = slice(y["joints"], "joints", false);
  check(static_cast<bool>(y["arms"]) && y["arms"].IsMap(), spec, ": arms must map left / right to {pose, gripper}");
  const char* sides[2] = {"left", "right"};
  for (const auto& kv : y["arms"]) {
    const std::string side = kv.first.as<std::string>();
    check(side == "left" || side == "right", spec, ": arms.", side, ": expected left or right");
  }
  for (int a = 0; a < 2; ++a) {
    const YAML::Node arm = y["arms"][sides[a]];
    if (!arm) continue;
    const std::string key = std::string("arms.") + sides[a];
    m.pose[a] = slice(arm["pose"], key + ".pose", true);
    if (const YAML::Node fk = arm["fk"]) {
      check(!m.pose[a], spec, ": ", key, " has both a pose and fk");
      check(fk.IsMap() && fk["feature"] && fk["joints"] && fk["joints"].IsSequence() && fk["ee"], spec, ": ", key,
            ".fk must be {feature: NAME, offset: N, joints: [model joint names], ee: SITE_OR_BODY, ee_offset: [x, y, z]}");
      Fk f;
      f.joints = *slice(fk, key + ".fk", false);
      try {
        f.names = fk["joints"].as<std::vector<std::string>>();
        f.ee = fk["ee"].as<std::string>();
        if (fk["ee_offset"]) {
          const auto v = fk["ee_offset"].as<std::vector<double>>();
          check(v.size() == 3, spec, ": ", key, ".fk.ee_offset has ", v.size(), " values, expected 3");
          f.ee_offset = Eigen::Vector3d(v[0], v[1], v[2]);
        }
      } catch (const YAML::Exception& e) {
        fail(spec, ": ", key, ".fk: ", e.msg);
      }
      check(!f.names.empty(), spec, ": ", key, ".fk.joints is empty");
      m.fk[a] = f;
      m.pose[a] = f.joints;  // the arm is present; its pose comes from fk
    }
    check(m.pose[a].has_value(), spec, ": ", key, " needs a pose or fk");
    m.gripper[a] = slice(arm["gripper"], std::string("arms.") + sides[a] + ".gripper", false);
  }
  check(m.pose[0] || m.pose[1], spec, ": arms names no arm");
  if (y["model"]) {
    const std::filesystem::path model = y["model"].as<std::string>();
    m.model = model.is_absolute() ? model.string() : (std::filesystem::path(spec).parent_path() / model).string();
  }
  check(!(m.fk[0] || m.fk[1]) || !m.model.empty(), spec, ": arms use fk but the map names no model (model: FILE.xml|.urdf)");
  if (y["gripper"]) {
    m.gripper_open = y["gripper"]["open"] ? y["gripper"]["open"].as<double>() : 0.0;
    m.gripper_closed = y["gripper"]["closed"] ? y["gripper"]["closed"].as<double>() : 1.0;
    check(m.gripper_open != m.gripper_closed, spec, ": gripper.open = gripper.closed = ", m.gripper_open);
  }
  check(static_cast<bool>(y["cameras"]) && y["cameras"].IsMap() && static_cast<bool>(y["cameras"]["ego"]), spec, ": cameras must name at least ego");
  for (const auto& kv : y["cameras"]) {
    const std::string c = kv.first.as<std::string>();
    check(c == "ego" || c == "wrist_left" || c == "wrist_right", spec, ": cameras.", c,
          ": expected ego, wrist_left or wrist_right");
    m.cameras[c] = kv.second.as<std::string>();
  }
  if (y["intrinsics"]) {
    for (const auto& kv : y["intrinsics"]) {
      const std::string c = kv.first.as<std::string>();
      std::array<double, 4> v{};
      const char* keys[4] = {"fx", "fy", "cx", "cy"};
      for (int k = 0; k < 4; ++k) {
        check(static_cast<bool>(kv.second[keys[k]]), spec, ": intrinsics.", c, ".", keys[k], " is missing");
        v[static_cast<size_t>(k)] = kv.second[keys[k]].as<double>();
      }
      m.intrinsics[c] = v;
    }
  }
  return m;
}

json load_json(const std::string& path) {
  check(fs::exists(path), path, ": not found (is this a LeRobot dataset root?)");
  const json j = json::parse(fs::read_text(path), nullptr, false);
  check(!j.is_discarded() && j.is_object(), path, ": not a JSON object");
  return j;
}

template <typename T>
T field(const json& j, const std::string& key, const std::string& where) {
  check(j.contains(key), where, ": key '", key, "' is missing");
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    fail(where, ": key '", key, "' = ", j.at(key).dump(), " has the wrong type");
  }
}

// "{episode_chunk:03d}"-style templates of info.json.
std::string expand(const std::string& pattern, const std::map<std::string, std::string>& strings,
                   const std::map<std::string, int64_t>& ints, const std::string& where) {
  static const std::regex field_re(R"(\{([a-z_]+)(?::0?(\d+)d)?\})");
  std::string out;
  auto begin = std::sregex_iterator(pattern.begin(), pattern.end(), field_re);
  size_t last = 0;
  for (auto it = begin; it != std::sregex_iterator(); ++it) {
    out += pattern.substr(last, static_cast<size_t>(it->position()) - last);
    const std::string name = (*it)[1];
    if (strings.count(name)) {
      out += strings.at(name);
    } else {
      check(ints.count(name), where, ": path template field '{", name, "}' is unknown");
      std::string v = std::to_string(ints.at(name));
      const size_t width = (*it)[2].matched ? std::stoul((*it)[2]) : 0;
      if (v.size() < width) v.insert(0, width - v.size(), '0');
      out += v;
    }
    last = static_cast<size_t>(it->position() + it->length());
  }
  return out + pattern.substr(last);
}

struct EpisodeRef {
  int64_t index = 0, length = 0, from = 0, to = 0;
  std::string task;
  std::string data_path;
  std::map<std::string, std::pair<std::string, double>> videos;  // feature -> file, from_timestamp
};

// A per-frame float feature of the rows [first, first + T) of a data file: T x width.
struct Feature {
  int64_t width = 0;
  std::vector<float> values;
};

// A `prestacked_float32` feature (EgoVerse's processed_v2): per frame a [chunk, dim] array of
// this frame's and the next frames' values, the episode's last one repeated past its end
// (EgoVerse's prestack_future). The frame's own value is offset 0, so that is what the import
// reads ([rows x dim]); first it checks that offset 1 of every frame but an episode's last is the
// next frame's offset 0, which fails where the array is stacked some other way.
Feature prestacked_current(const parquet::File& f, const std::string& name, const std::vector<int64_t>& episode_index) {
  std::vector<float> all;
  const auto [chunk, dim] = f.float_tensor3(name, all);
  check(chunk >= 1 && dim >= 1, f.path(), ": prestacked feature '", name, "' has shape [", chunk, ", ", dim, "]");
  const int64_t rows = f.rows();
  Feature out;
  out.width = dim;
  out.values.resize(static_cast<size_t>(rows * dim));
  for (int64_t r = 0; r < rows; ++r)
    std::copy_n(all.begin() + r * chunk * dim, dim, out.values.begin() + r * dim);
  if (chunk < 2) return out;
  for (int64_t r = 0; r + 1 < rows; ++r) {
    if (episode_index[static_cast<size_t>(r)] != episode_index[static_cast<size_t>(r) + 1]) continue;
    for (int64_t k = 0; k < dim; ++k) {
      const float ahead = all[static_cast<size_t>((r * chunk + 1) * dim + k)];
      const float next = out.values[static_cast<size_t>((r + 1) * dim + k)];
      check(ahead == next, f.path(), ": prestacked feature '", name, "' row ", r, " offset 1 [", k, "] = ", ahead,
            ", but row ", r + 1, " offset 0 = ", next, " (not stacked from the following frames)");
    }
  }
  return out;
}

}  // namespace

LerobotSummary import_lerobot(const LerobotImportOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  check(!o.root.empty() && !o.out.empty(), "import-lerobot: a dataset root and --out are required");
  check_embodiment(o.embodiment, "import-lerobot --embodiment");
  Map map = load_map(o.map);
  // Forward kinematics for arms the map computes from joints: the model is loaded once and its
  // joints resolved now, so an unknown joint fails before anything is read.
  std::unique_ptr<ModelKinematics> kinematics;
  std::vector<int> fk_addresses[2];
  if (!map.model.empty()) {
    kinematics = std::make_unique<ModelKinematics>(map.model);
    for (int a = 0; a < 2; ++a)
      if (map.fk[a])
        for (const auto& joint : map.fk[a]->names) fk_addresses[a].push_back(kinematics->joint_address(joint));
  }
  const std::string info_path = fs::join(o.root, "meta/info.json");
  const json info = load_json(info_path);
  const std::string version = field<std::string>(info, "codebase_version", info_path);
  check(version == "v2.0" || version == "v2.1" || version == "v3.0", info_path, ": codebase_version = '", version,
        "', expected v2.0, v2.1 or v3.0");
  const double fps = field<double>(info, "fps", info_path);
  check(fps > 0, info_path, ": fps = ", fps, " must be positive");
  const json features = field<json>(info, "features", info_path);
  check(features.is_object(), info_path, ": features must be an object");
  const std::string data_template = field<std::string>(info, "data_path", info_path);
  const std::string video_template = info.contains("video_path") && info["video_path"].is_string()
                                         ? info["video_path"].get<std::string>() : "";
  // Episodes per chunk folder: 0 divided every episode index by zero (issue 46, SIGFPE).
  const int64_t chunks_size = info.contains("chunks_size") ? field<int64_t>(info, "chunks_size", info_path) : 1000;
  check(chunks_size > 0, info_path, ": chunks_size = ", chunks_size, " must be positive");
  if (map.wrists_optional)
    for (const char* wrist : {"wrist_left", "wrist_right"})
      if (!features.contains(map.cameras[wrist])) map.cameras.erase(wrist);
  for (const auto& [camera, feature] : map.cameras)
    check(features.contains(feature), info_path, ": the map's camera '", camera, "' is feature '", feature,
          "', which the dataset does not have");
  const json egowam = info.value("egowam", json::object());
  std::map<int64_t, json> egowam_episodes;
  if (egowam.contains("episodes"))
    for (const auto& e : egowam["episodes"]) egowam_episodes[e.value("episode_index", int64_t{-1})] = e.value("egowam", json::object());

  // The episodes and where their rows and frames are.
  std::vector<EpisodeRef> episodes;
  if (version == "v3.0") {
    std::vector<std::string> files;
    const std::string dir = fs::join(o.root, "meta/episodes");
    check(fs::is_directory(dir), dir, ": not found (a v3.0 dataset lists its episodes there)");
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
      if (e.path().extension() == ".parquet") files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    check(!files.empty(), dir, ": no episode Parquet files");
    for (const auto& path : files) {
      const parquet::File f = parquet::File::open(path);
      const auto index = f.int64s("episode_index"), length = f.int64s("length");
      const auto from = f.int64s("dataset_from_index"), to = f.int64s("dataset_to_index");
      const auto chunk = f.int64s("data/chunk_index"), file = f.int64s("data/file_index");
      const parquet::Column tasks = f.read("tasks");
      std::map<std::string, std::vector<int64_t>> video_chunk, video_file;
      std::map<std::string, std::vector<double>> video_from;
      for (const auto& [camera, feature] : map.cameras) {
        if (features[feature].value("dtype", "") != "video") continue;
        video_chunk[feature] = f.int64s("videos/" + feature + "/chunk_index");
        video_file[feature] = f.int64s("videos/" + feature + "/file_index");
        video_from[feature] = f.doubles("videos/" + feature + "/from_timestamp");
      }
      for (size_t r = 0; r < index.size(); ++r) {
        EpisodeRef e;
        e.index = index[r];
        e.length = length[r];
        e.from = from[r];
        e.to = to[r];
        check(e.to - e.from == e.length && e.length > 0, path, ": episode ", e.index, " spans rows ", e.from, "..", e.to,
              " but has length ", e.length);
        const int64_t first = tasks.offsets.empty() ? 0 : tasks.offsets[r];
        e.task = tasks.offsets.empty() ? tasks.bytes.at(r)
                 : tasks.offsets[r + 1] > first ? tasks.bytes.at(static_cast<size_t>(first)) : "";
        e.data_path = fs::join(o.root, expand(data_template, {}, {{"chunk_index", chunk[r]}, {"file_index", file[r]}}, info_path));
        for (const auto& [feature, chunks] : video_chunk)
          e.videos[feature] = {fs::join(o.root, expand(video_template, {{"video_key", feature}},
                                                       {{"chunk_index", chunks[r]}, {"file_index", video_file[feature][r]}},
                                                       info_path)),
                               video_from[feature][r]};
        episodes.push_back(e);
      }
    }
  } else {
    const std::string path = fs::join(o.root, "meta/episodes.jsonl");
    check(fs::exists(path), path, ": not found");
    const std::string text = fs::read_text(path);
    size_t pos = 0, line = 0;
    while (pos < text.size()) {
      const size_t end = std::min(text.find('\n', pos), text.size());
      const std::string row = text.substr(pos, end - pos);
      pos = end + 1;
      ++line;
      if (row.find_first_not_of(" \t\r") == std::string::npos) continue;
      const json j = json::parse(row, nullptr, false);
      const std::string where = path + ": line " + std::to_string(line);
      check(!j.is_discarded() && j.is_object(), where, ": not a JSON object");
      EpisodeRef e;
      e.index = field<int64_t>(j, "episode_index", where);
      e.length = field<int64_t>(j, "length", where);
      check(e.length > 0, where, ": length = ", e.length);
      const auto tasks = field<std::vector<std::string>>(j, "tasks", where);
      e.task = tasks.empty() ? "" : tasks.front();
      const int64_t chunk = e.index / chunks_size;
      e.data_path = fs::join(o.root, expand(data_template, {}, {{"episode_chunk", chunk}, {"episode_index", e.index}}, info_path));
      for (const auto& [camera, feature] : map.cameras)
        if (features[feature].value("dtype", "") == "video")
          e.videos[feature] = {fs::join(o.root, expand(video_template, {{"video_key", feature}},
                                                       {{"episode_chunk", chunk}, {"episode_index", e.index}}, info_path)),
                               0.0};
      episodes.push_back(e);
    }
  }
  check(!episodes.empty(), o.root, ": the dataset lists no episodes");
  // Issue 46 item 9: a duplicated episode line imported the episode twice.
  std::set<int64_t> listed;
  for (const auto& e : episodes)
    check(listed.insert(e.index).second, o.root, ": episode ", e.index, " is listed twice in its episode metadata");

  const std::array<geo::SE3, 2> T_base_cam = egoverse::load_extrinsics(o.extrinsics);
  fs::check_output_apart(o.out, o.root);
  DatasetWriterOptions wo;
  wo.source = "lerobot";
  wo.overwrite = o.overwrite;
  wo.compression = o.compression;
  DatasetWriter writer(o.out, wo);
  LerobotSummary summary;
  std::set<std::string> video_files;  // v3.0 keeps many episodes in one file
  Progress progress("import-lerobot", static_cast<int64_t>(episodes.size()), "episodes");
  std::string open_path;
  std::optional<parquet::File> data;
  std::vector<int64_t> episode_index;  // of the open data file, read once per file
  std::map<std::string, Feature> columns;  // whole float columns of the open data file, read on first use
  std::map<std::string, std::vector<std::string>> image_columns;  // its image structs' bytes, likewise
  std::vector<double> timestamps;
  for (const auto& ref : episodes) {
    if (ref.data_path != open_path) {
      data = parquet::File::open(ref.data_path);
      open_path = ref.data_path;
      episode_index = data->int64s("episode_index");
      timestamps = data->doubles("timestamp");
      columns.clear();
      image_columns.clear();
    }
    const parquet::File& f = *data;
    const std::string where = ref.data_path + ": episode " + std::to_string(ref.index);
    // This episode's rows of the file.
    int64_t first = -1;
    for (size_t r = 0; r < episode_index.size(); ++r)
      if (episode_index[r] == ref.index) {
        first = static_cast<int64_t>(r);
        break;
      }
    check(first >= 0 && first + ref.length <= f.rows(), where, ": rows for the episode's ", ref.length, " frames not found");
    for (int64_t r = first; r < first + ref.length; ++r)
      check(episode_index[static_cast<size_t>(r)] == ref.index, where, ": row ", r, " belongs to episode ",
            episode_index[static_cast<size_t>(r)]);
    // Issue 46 item 9: a length shorter than the episode's rows cut it silently (253 frames to 100).
    const int64_t next = first + ref.length;
    if (next < f.rows() && episode_index[static_cast<size_t>(next)] == ref.index) {
      int64_t rows = ref.length;
      while (first + rows < f.rows() && episode_index[static_cast<size_t>(first + rows)] == ref.index) ++rows;
      fail(where, ": the episode metadata says ", ref.length, " frames, the data file holds ", rows,
           " rows of it");
    }
    const int64_t T = ref.length;
    // A float column of the file, [rows x width]; this episode's frame t is row first + t.
    auto feature = [&](const std::string& name) -> const Feature& {
      auto it = columns.find(name);
      if (it != columns.end()) return it->second;
      Feature out;
      const parquet::ColumnInfo& column = f.column(name);
      if (column.list && column.max_rep == 2) {
        out = prestacked_current(f, name, episode_index);
      } else if (column.list) {
        out.width = f.float_matrix(name, out.values);
      } else {
        const auto v = f.doubles(name);
        out.values.assign(v.begin(), v.end());
        out.width = 1;
      }
      return columns[name] = std::move(out);
    };
    auto values = [&](const Slice& s, int64_t count, int64_t t, const std::string& key) {
      check(f.contains(s.feature), where, ": the map's ", key, " is feature '", s.feature, "', which the file does not have");
      const Feature& v = feature(s.feature);
      check(s.offset + count <= v.width, where, ": the map's ", key, " reads ", s.feature, "[", s.offset, ":",
            s.offset + count, "] of a feature with ", v.width, " values");
      std::vector<double> out(static_cast<size_t>(count));
      for (int64_t k = 0; k < count; ++k)
        out[static_cast<size_t>(k)] = v.values[static_cast<size_t>((first + t) * v.width + s.offset + k)];
      return out;
    };
    auto pose_at = [&](const Slice& s, int64_t t, const std::string& key) {
      const bool rpy = s.format == "xyz_rpy";
      const auto v = values(s, rpy ? 6 : 7, t, key);
      const std::string at = where + " " + key + " frame " + std::to_string(t);
      return rpy ? pose_from_rpy(v.data(), at) : pose_from_quat(v.data(), s.format == "xyz_quat_xyzw" ? "xyzw" : "wxyz", at);
    };
    auto fk_pose = [&](int a, int64_t t) {
      const Fk& fk = *map.fk[a];
      const auto q = values(fk.joints, static_cast<int64_t>(fk.names.size()), t, std::string(a ? "arms.right" : "arms.left") + ".fk");
      kinematics->set(fk_addresses[a], q);
      return kinematics->pose(fk.ee, fk.ee_offset);
    };

    Episode ep;
    ep.meta.embodiment = o.embodiment;
    ep.meta.task = ref.task;
    ep.meta.fps = fps;
    ep.meta.source = "lerobot";
    if (egowam_episodes.count(ref.index)) {
      const json& e = egowam_episodes[ref.index];
      ep.meta.scene = e.value("scene", "");
      ep.meta.success = e.value("success", -1);
      ep.meta.seed = e.value("seed", int64_t{-1});
    }
    for (int64_t t = 0; t < T; ++t) {
      ep.t_ns.push_back(std::llround(timestamps[static_cast<size_t>(first + t)] * 1e9));
      check(t == 0 || ep.t_ns.back() > ep.t_ns[ep.t_ns.size() - 2], where, ": timestamp does not increase at frame ", t);
    }
    PoseList world_cam(static_cast<size_t>(T), Pose::Identity());
    if (map.camera_pose)
      for (int64_t t = 0; t < T; ++t) world_cam[static_cast<size_t>(t)] = pose_at(*map.camera_pose, t, "camera_pose").matrix();
    PoseList* ee[2] = {&ep.T_world_ee_left, &ep.T_world_ee_right};
    ep.gripper.assign(static_cast<size_t>(2 * T), 0.0f);
    ep.tracked.assign(static_cast<size_t>(2 * T), 1);
    for (int a = 0; a < 2; ++a) {
      const std::string key = a == 0 ? "arms.left" : "arms.right";
      for (int64_t t = 0; t < T; ++t) {
        const size_t i = static_cast<size_t>(t);
        const geo::SE3 wc = geo::SE3::from_matrix_unchecked(world_cam[i]);
        if (!map.pose[a]) {  // an arm the dataset does not have: untracked, at the camera
          ee[a]->push_back(world_cam[i]);
          ep.tracked[2 * i + static_cast<size_t>(a)] = 0;
          continue;
        }
        const geo::SE3 p = map.fk[a] ? fk_pose(a, t) : pose_at(*map.pose[a], t, key + ".pose");
        const geo::SE3 world_ee = map.frame == "camera" ? wc * p
                                  : map.frame == "world" ? p
                                                         : wc * T_base_cam[static_cast<size_t>(a)].inverse() * p;
        ee[a]->push_back(world_ee.matrix());
        if (map.gripper[a]) {
          const double g = values(*map.gripper[a], 1, t, key + ".gripper")[0];
          ep.gripper[2 * i + static_cast<size_t>(a)] =
              static_cast<float>((g - map.gripper_open) / (map.gripper_closed - map.gripper_open));
        }
      }
    }
    if (map.tracked && f.contains(map.tracked->feature))
      for (int64_t t = 0; t < T; ++t) {
        const auto v = values(*map.tracked, 2, t, "tracked");
        for (int a = 0; a < 2; ++a)
          if (map.pose[a]) ep.tracked[2 * static_cast<size_t>(t) + static_cast<size_t>(a)] = v[static_cast<size_t>(a)] > 0.5;
      }
    if (std::all_of(ep.tracked.begin(), ep.tracked.end(), [](uint8_t v) { return v == 1; })) ep.tracked.clear();
    if (map.joints && f.contains(map.joints->feature)) {
      const Feature& q = feature(map.joints->feature);
      ep.num_joints = static_cast<int>(q.width - map.joints->offset);
      for (int64_t t = 0; t < T; ++t)
        for (int64_t k = map.joints->offset; k < q.width; ++k)
          ep.joints_q.push_back(q.values[static_cast<size_t>((first + t) * q.width + k)]);
    }

    // Cameras: videos located by timestamp, or Parquet image structs.
    for (const auto& [camera, name] : map.cameras) {
      const json& spec = features[name];
      CameraStream cam;
      const std::string dtype = spec.value("dtype", "");
      if (dtype == "video") {
        const auto& [path, from] = ref.videos.at(name);
        video::Reader reader(path);
        std::vector<double> times;
        for (int64_t t = 0; t < T; ++t) times.push_back(from + timestamps[static_cast<size_t>(first + t)]);
        const auto frames = reader.frames_at(times, 0.5 / fps);  // LeRobot tolerates up to a fraction of a frame
        cam.height = reader.height();
        cam.width = reader.width();
        for (const auto& fr : frames) cam.rgb.insert(cam.rgb.end(), fr.rgb.begin(), fr.rgb.end());
        video_files.insert(path);
      } else if (dtype == "image") {
        auto it = image_columns.find(name);
        if (it == image_columns.end()) it = image_columns.emplace(name, f.strings(name + ".bytes")).first;
        const std::vector<std::string>& images = it->second;
        for (int64_t t = 0; t < T; ++t) {
          const std::string& bytes = images[static_cast<size_t>(first + t)];
          const cv::Mat bgr = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data())),
                                           cv::IMREAD_COLOR);
          check(!bgr.empty(), where, ": ", name, " frame ", t, " is not a decodable image");
          check(t == 0 || (bgr.rows == cam.height && bgr.cols == cam.width), where, ": ", name, " frame ", t, " is ",
                bgr.cols, "x", bgr.rows, ", frame 0 is ", cam.width, "x", cam.height);
          cam.height = bgr.rows;
          cam.width = bgr.cols;
          cv::Mat rgb;
          cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
          cam.rgb.insert(cam.rgb.end(), rgb.data, rgb.data + rgb.total() * 3);
        }
      } else {
        fail(info_path, ": feature '", name, "' has dtype '", dtype, "', expected video or image for camera '", camera, "'");
      }
      if (map.intrinsics.count(camera)) {
        const auto& k = map.intrinsics.at(camera);
        cam.K << k[0], 0, k[2], 0, k[1], k[3], 0, 0, 1;
      } else if (egowam.contains("cameras") && egowam["cameras"].contains(camera)) {
        const auto K = egowam["cameras"][camera].value("K", std::vector<double>{});
        check(K.size() == 9, info_path, ": egowam.cameras.", camera, ".K must have 9 values");
        cam.K << K[0], K[1], K[2], K[3], K[4], K[5], K[6], K[7], K[8];
      } else {
        if (summary.episodes == 0)
          log_warn("import-lerobot: no intrinsics for camera '", camera, "' (map key intrinsics.", camera,
                   "): assuming fx = fy = width, centred");
        cam.K << cam.width, 0, cam.width / 2.0, 0, cam.width, cam.height / 2.0, 0, 0, 1;
      }
      if (camera == "ego") cam.T_world_cam = world_cam;
      ep.cameras[camera] = std::move(cam);
    }
    writer.add(ep);
    summary.frames += T;
    ++summary.episodes;
    progress.tick(1);
  }
  progress.finish();
  writer.finish();
  summary.videos = static_cast<int64_t>(video_files.size());
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace egowam::importers
