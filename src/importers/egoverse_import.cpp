// `egowam import-egoverse`: EgoVerse Zarr episodes -> egowam episodes (io/import/egoverse.h).
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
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
#include "egowam/run/identity.h"

namespace egowam::importers {

using namespace io;  // the episode store and dataset folders it writes

using json = nlohmann::json;

// ---- shared with the exporter (egoverse_common.h) ----
namespace egoverse {

Intrinsics Intrinsics::scaled(int to_width, int to_height) const {
  Intrinsics out = *this;
  const double sx = static_cast<double>(to_width) / width, sy = static_cast<double>(to_height) / height;
  out.fx *= sx;
  out.cx *= sx;
  out.fy *= sy;
  out.cy *= sy;
  out.width = to_width;
  out.height = to_height;
  return out;
}

Eigen::Matrix3d Intrinsics::K() const {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = fx;
  K(1, 1) = fy;
  K(0, 2) = cx;
  K(1, 2) = cy;
  return K;
}

geo::SE3 pose_from7(const double* v, const std::string& where) {
  for (int i = 0; i < 7; ++i)
    if (!std::isfinite(v[i])) fail(where, ": value ", v[i], " at column ", i, " is not finite");
  const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
  const double norm = q.norm();
  if (std::abs(norm - 1) > 1e-3)
    fail(where, ": quaternion [", v[3], ", ", v[4], ", ", v[5], ", ", v[6], "] has norm ", norm,
         ", expected a unit quaternion (w first)");
  return geo::SE3(q.normalized(), Eigen::Vector3d(v[0], v[1], v[2]));
}

void pose_to7(const geo::SE3& pose, double* out) {
  const Eigen::Quaterniond q = pose.quat();
  out[0] = pose.t.x();
  out[1] = pose.t.y();
  out[2] = pose.t.z();
  out[3] = q.w();
  out[4] = q.x();
  out[5] = q.y();
  out[6] = q.z();
}

namespace {

YAML::Node load_yaml(const std::string& path, const char* what) {
  if (!fs::exists(path)) fail(path, ": no such ", what, " file (or name: ", what == std::string("extrinsics") ? "identity" : "aria", ")");
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    fail(path, ": invalid ", what, " file: ", e.what());
  }
}

double number_at(const YAML::Node& node, const std::string& key, const std::string& path) {
  const YAML::Node v = node[key];
  if (!v || !v.IsScalar()) fail(path, ": key '", key, "' missing or not a number");
  try {
    return v.as<double>();
  } catch (const YAML::Exception&) {
    fail(path, ": key '", key, "' = '", v.Scalar(), "', expected a number");
  }
}

}  // namespace

std::array<geo::SE3, 2> load_extrinsics(const std::string& spec) {
  if (spec.empty() || spec == "identity") return {geo::SE3::identity(), geo::SE3::identity()};
  const YAML::Node root = load_yaml(spec, "extrinsics");
  std::array<geo::SE3, 2> out;
  const char* keys[2] = {"T_base_cam_left", "T_base_cam_right"};
  for (int side = 0; side < 2; ++side) {
    const YAML::Node m = root[keys[side]];
    if (!m || !m.IsSequence() || m.size() != 4) fail(spec, ": key '", keys[side], "' missing or not a 4 x 4 list");
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r) {
      if (!m[r].IsSequence() || m[r].size() != 4) fail(spec, ": key '", keys[side], "' row ", r, " is not 4 numbers");
      for (int c = 0; c < 4; ++c) {
        try {
          T(r, c) = m[r][c].as<double>();
        } catch (const YAML::Exception&) {
          fail(spec, ": key '", keys[side], "' row ", r, " column ", c, " is not a number");
        }
      }
    }
    out[static_cast<size_t>(side)] = geo::SE3::from_matrix(T, spec + ": key '" + keys[side] + "'", 1e-4);
  }
  return out;
}

std::optional<Intrinsics> load_intrinsics(const std::string& spec, const std::string& camera) {
  if (spec == "aria") {
    if (camera != "front_1") return std::nullopt;
    return Intrinsics{kAriaFocal, kAriaFocal, kAriaCx, kAriaCy, kAriaWidth, kAriaHeight};
  }
  const YAML::Node root = load_yaml(spec, "intrinsics");
  YAML::Node node = root["fx"] ? (camera == "front_1" ? root : YAML::Node()) : root[camera];
  if (!node) return std::nullopt;
  const std::string where = spec + (root["fx"] ? "" : ": " + camera);
  Intrinsics k{number_at(node, "fx", where), number_at(node, "fy", where), number_at(node, "cx", where),
               number_at(node, "cy", where), static_cast<int>(number_at(node, "width", where)),
               static_cast<int>(number_at(node, "height", where))};
  if (!(k.fx > 0 && k.fy > 0 && k.width > 0 && k.height > 0))
    fail(where, ": intrinsics need fx, fy, width and height > 0");
  return k;
}

namespace {
Eigen::Vector3d point(const double* kp, int slot) { return Eigen::Vector3d(kp[3 * slot], kp[3 * slot + 1], kp[3 * slot + 2]); }
void set_point(std::array<double, 63>& kp, int slot, const Eigen::Vector3d& p) {
  for (int i = 0; i < 3; ++i) kp[static_cast<size_t>(3 * slot + i)] = p[i];
}
}  // namespace

std::optional<geo::HandLandmarks> landmarks_from_keypoints(const double* kp, bool left) {
  for (int i = 0; i < 3 * kKeypoints; ++i)
    if (!std::isfinite(kp[i]) || std::abs(kp[i]) >= kMarkerThreshold) return std::nullopt;
  geo::HandLandmarks h;
  h.wrist = point(kp, 0);
  h.thumb_tip = point(kp, 4);
  h.index_tip = point(kp, 8);
  h.middle_tip = point(kp, 12);
  h.palm = (point(kp, 0) + point(kp, 5) + point(kp, 9) + point(kp, 13) + point(kp, 17)) / 5.0;
  const Eigen::Vector3d a = point(kp, 5) - point(kp, 0), b = point(kp, 17) - point(kp, 0);
  h.palm_normal = left ? b.cross(a) : a.cross(b);
  return h;
}

double tip_distance(const double* kp) { return ((point(kp, 8) + point(kp, 12)) / 2.0 - point(kp, 4)).norm(); }

geo::SE3 palm_from_grasp(const geo::SE3& grasp, const EgoverseHandOptions& hands) {
  return geo::SE3(grasp.R, grasp.t - hands.grasp_depth_m * grasp.R.col(0));
}

std::array<double, 63> keypoints_for_grasp(const geo::SE3& grasp, double closure, bool left,
                                           const EgoverseHandOptions& hands) {
  // In the grasp frame: x the palm normal, y thumb -> fingertips (right; reversed on the left),
  // z towards the index finger. The palm plane holds u (wrist -> fingers) and s (across the
  // knuckles, little -> index), chosen so that the landmark rule of landmarks_from_keypoints
  // gives back x as the normal.
  const Eigen::Vector3d x = grasp.R.col(0), y = grasp.R.col(1), z = grasp.R.col(2);
  const Eigen::Vector3d u = z, s = left ? Eigen::Vector3d(-y) : y;
  const Eigen::Vector3d palm = grasp.t - hands.grasp_depth_m * x;
  std::array<double, 63> kp{};
  const Eigen::Vector3d wrist = palm - 0.08 * u;
  const Eigen::Vector3d mcp[4] = {palm + 0.02 * u + 0.03 * s, palm + 0.02 * u + 0.01 * s, palm + 0.02 * u - 0.01 * s,
                                  palm + 0.02 * u - 0.03 * s};  // index, middle, ring, little
  const double c = std::clamp(closure, 0.0, 1.0);
  const double d = hands.grip_open_m - c * (hands.grip_open_m - hands.grip_closed_m);
  const Eigen::Vector3d toward_tips = left ? Eigen::Vector3d(-y) : y;  // thumb -> fingertips
  const Eigen::Vector3d thumb_tip = grasp.t - 0.5 * d * toward_tips, tips_mid = grasp.t + 0.5 * d * toward_tips;
  const Eigen::Vector3d index_tip = tips_mid + 0.005 * s, middle_tip = tips_mid - 0.005 * s;
  const Eigen::Vector3d finger = middle_tip - mcp[1];
  const Eigen::Vector3d tip[4] = {index_tip, middle_tip, mcp[2] + finger, mcp[3] + 0.8 * finger};
  set_point(kp, 0, wrist);
  for (int j = 1; j <= 4; ++j) set_point(kp, j, wrist + (thumb_tip - wrist) * (j / 4.0));  // thumb 1..tip
  for (int f = 0; f < 4; ++f) {
    const int base = 5 + 4 * f;  // MCP, PIP, DIP, tip
    for (int j = 0; j < 4; ++j) set_point(kp, base + j, mcp[f] + (tip[f] - mcp[f]) * (j / 3.0));
  }
  return kp;
}

std::string platform_of(const std::string& embodiment, const std::string& where) {
  auto starts = [&](const char* p) { return embodiment.rfind(p, 0) == 0; };
  if (starts("aria") || starts("mecka")) return "human";
  if (starts("eva")) return "robot";
  fail(where, ": attributes.embodiment = '", embodiment,
       "' is not supported (aria_* and mecka_* human episodes, eva_* robot episodes)");
}

}  // namespace egoverse

namespace {

using namespace egoverse;

// An episode longer than this is refused before anything is allocated per frame (38 h at 30 fps).
constexpr int64_t kMaxFrames = int64_t{1} << 22;

// A required integer / number / string attribute.
const json& attribute(const json& attrs, const char* key, const std::string& where) {
  auto it = attrs.find(key);
  if (it == attrs.end()) fail(where, ": attributes.", key, " is missing");
  return *it;
}

class EpisodeSource {
 public:
  EpisodeSource(const std::string& dir, const EgoverseImportOptions& options)
      : group_(zarr::Group::open(dir)), where_(fs::join(dir, "zarr.json")), options_(options) {
    const json& attrs = group_.attributes();
    const json& embodiment = attribute(attrs, "embodiment", where_);
    if (!embodiment.is_string()) fail(where_, ": attributes.embodiment = ", embodiment.dump(), ", expected a string");
    embodiment_ = embodiment.get<std::string>();
    platform_ = platform_of(embodiment_, where_);
    const json& total = attribute(attrs, "total_frames", where_);
    if (!total.is_number_integer() || total.get<int64_t>() < 1)
      fail(where_, ": attributes.total_frames = ", total.dump(), ", expected a positive integer");
    frames_ = total.get<int64_t>();
    if (frames_ > kMaxFrames)
      fail(where_, ": attributes.total_frames = ", frames_, " is more than the ", kMaxFrames,
           " frames an episode may have here");
    // Every array must hold total_frames rows: the ego camera's, checked before anything is
    // allocated per frame.
    const std::string ego = "images.front_1";
    if (group_.contains(ego)) {
      const zarr::Array images = group_.array(ego);
      if (images.shape().size() != 1 || images.shape()[0] < frames_)
        fail(array_where(ego), ": shape ", format_shape(images.shape()), ", expected [>= total_frames = ", frames_, "]");
    }
    const json& fps = attribute(attrs, "fps", where_);
    if (!fps.is_number() || !(fps.get<double>() > 0)) fail(where_, ": attributes.fps = ", fps.dump(), ", expected a number > 0");
    fps_ = fps.get<double>();
  }

  const std::string& platform() const { return platform_; }
  int64_t frames() const { return frames_; }
  double fps() const { return fps_; }
  const zarr::Group& group() const { return group_; }
  std::string text_attribute(const char* key) const {
    auto it = group_.attributes().find(key);
    return it != group_.attributes().end() && it->is_string() ? it->get<std::string>() : std::string();
  }

  // The first total_frames rows of `key`, `cols` values each ([T] or [T, 1] when cols = 1).
  std::vector<double> rows(const std::string& key, int64_t cols) const {
    const zarr::Array a = group_.array(key);
    check_rows(a, key, cols);
    std::vector<double> v = a.read_double();
    v.resize(static_cast<size_t>(frames_ * cols));
    return v;
  }

  std::vector<int64_t> int_rows(const std::string& key) const {
    const zarr::Array a = group_.array(key);
    check_rows(a, key, 1);
    std::vector<int64_t> v = a.read_int64();
    v.resize(static_cast<size_t>(frames_));
    return v;
  }

  PoseList poses(const std::string& key) const {
    const std::vector<double> v = rows(key, 7);
    PoseList out(static_cast<size_t>(frames_));
    for (int64_t t = 0; t < frames_; ++t)
      out[static_cast<size_t>(t)] = pose_from7(&v[static_cast<size_t>(7 * t)], array_where(key) + " row " + std::to_string(t)).matrix();
    return out;
  }

  // The JPEG frames of `images.<camera>`, decoded to RGB (resized when asked); K as given.
  CameraStream camera(const std::string& camera, const std::optional<Intrinsics>& intrinsics) const {
    const std::string key = "images." + camera;
    const zarr::Array a = group_.array(key);
    if (a.dtype().kind != zarr::Kind::kBytes)
      fail(array_where(key), ": data type ", a.dtype().name, ", expected variable_length_bytes (JPEG frames)");
    if (a.shape().size() != 1 || a.shape()[0] < frames_)
      fail(array_where(key), ": shape ", format_shape(a.shape()), ", expected [>= total_frames = ", frames_, "]");
    const std::vector<std::string> jpegs = a.read_bytes();
    CameraStream cam;
    int stored_w = 0, stored_h = 0;
    for (int64_t t = 0; t < frames_; ++t) {
      const std::string& bytes = jpegs[static_cast<size_t>(t)];
      cv::Mat image;
      if (!bytes.empty()) {
        const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
        image = cv::imdecode(buffer, cv::IMREAD_COLOR);
      }
      if (image.empty())
        fail(array_where(key), ": frame ", t, " (", bytes.size(), " bytes) is not a decodable image");
      if (t == 0) {
        stored_w = image.cols;
        stored_h = image.rows;
        cam.width = options_.width > 0 ? options_.width : stored_w;
        cam.height = options_.height > 0 ? options_.height : stored_h;
        cam.rgb.resize(static_cast<size_t>(frames_) * cam.width * cam.height * 3);
      } else if (image.cols != stored_w || image.rows != stored_h) {
        fail(array_where(key), ": frame ", t, " is ", image.cols, "x", image.rows, ", frame 0 is ", stored_w, "x", stored_h);
      }
      if (image.cols != cam.width || image.rows != cam.height)
        cv::resize(image, image, cv::Size(cam.width, cam.height), 0, 0, cv::INTER_AREA);
      cv::Mat rgb(cam.height, cam.width, CV_8UC3, cam.rgb.data() + static_cast<size_t>(t) * cam.width * cam.height * 3);
      cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB);
    }
    if (intrinsics) cam.K = intrinsics->scaled(stored_w, stored_h).scaled(cam.width, cam.height).K();
    return cam;
  }

  // Intrinsics of a camera: --intrinsics, else attributes.intrinsics.<camera>, else (front_1 of
  // an Aria-equipped platform) the Aria constant.
  std::optional<Intrinsics> intrinsics(const std::string& camera) const {
    if (!options_.intrinsics.empty()) return load_intrinsics(options_.intrinsics, camera);
    const json& attrs = group_.attributes();
    if (attrs.contains("intrinsics") && attrs["intrinsics"].is_object() && attrs["intrinsics"].contains(camera)) {
      const json& k = attrs["intrinsics"][camera];
      const std::string where = where_ + ": attributes.intrinsics." + camera;
      auto num = [&](const char* name) {
        if (!k.is_object() || !k.contains(name) || !k[name].is_number()) fail(where, ".", name, " missing or not a number");
        return k[name].get<double>();
      };
      Intrinsics out{num("fx"), num("fy"), num("cx"), num("cy"), static_cast<int>(num("width")), static_cast<int>(num("height"))};
      if (!(out.fx > 0 && out.fy > 0 && out.width > 0 && out.height > 0)) fail(where, ": fx, fy, width, height must be > 0");
      return out;
    }
    if (camera == "front_1" && (embodiment_.rfind("aria", 0) == 0 || embodiment_.rfind("eva", 0) == 0))
      return load_intrinsics("aria", camera);
    return std::nullopt;
  }

  std::string array_where(const std::string& key) const { return fs::join(fs::join(group_.dir(), key), "zarr.json"); }

 private:
  void check_rows(const zarr::Array& a, const std::string& key, int64_t cols) const {
    const auto& shape = a.shape();
    const bool ok = !shape.empty() && shape[0] >= frames_ &&
                    ((shape.size() == 2 && shape[1] == cols) || (shape.size() == 1 && cols == 1));
    if (!ok)
      fail(array_where(key), ": shape ", format_shape(shape), ", expected [>= total_frames = ", frames_, ", ", cols, "]");
    if (a.dtype().kind == zarr::Kind::kBytes)
      fail(array_where(key), ": data type ", a.dtype().name, ", expected numbers");
  }

  zarr::Group group_;
  std::string where_, embodiment_, platform_;
  int64_t frames_ = 0;
  double fps_ = 30;
  const EgoverseImportOptions& options_;
};

// Untracked frames take the nearest earlier tracked value (the first tracked one before it), so
// that interpolation over them stays sensible; pose/tracked says they are not meaningful.
void hold_untracked(PoseList& poses, std::vector<float>& gripper, int side, const std::vector<uint8_t>& tracked) {
  const size_t T = poses.size();
  std::optional<size_t> first;
  for (size_t t = 0; t < T && !first; ++t)
    if (tracked[2 * t + side]) first = t;
  if (!first) return;
  size_t last = *first;
  for (size_t t = 0; t < T; ++t) {
    if (tracked[2 * t + side]) {
      last = t;
      continue;
    }
    poses[t] = poses[last];
    gripper[2 * t + side] = gripper[2 * last + side];
  }
}

Episode read_episode_from(const std::string& zarr_dir, const EgoverseImportOptions& options) {
  const EpisodeSource src(zarr_dir, options);
  const int64_t T = src.frames();
  Episode ep;
  ep.meta.embodiment = src.platform();
  ep.meta.task = src.text_attribute("task_name");
  ep.meta.scene = src.text_attribute("task_description");
  ep.meta.fps = src.fps();
  ep.meta.source = "egoverse";
  // What export-egoverse kept of an egowam episode that EgoVerse has no key for.
  const auto own = src.group().attributes().find("egowam");
  if (own != src.group().attributes().end() && own->is_object()) {
    if (own->contains("success") && (*own)["success"].is_number_integer()) ep.meta.success = (*own)["success"].get<int>();
    if (own->contains("seed") && (*own)["seed"].is_number_integer()) ep.meta.seed = (*own)["seed"].get<int64_t>();
  }
  // Time.
  if (src.group().contains("obs_rgb_timestamps_ns")) {
    ep.t_ns = src.int_rows("obs_rgb_timestamps_ns");
    for (int64_t t = 1; t < T; ++t)
      if (ep.t_ns[static_cast<size_t>(t)] <= ep.t_ns[static_cast<size_t>(t - 1)])
        fail(src.array_where("obs_rgb_timestamps_ns"), ": row ", t, " = ", ep.t_ns[static_cast<size_t>(t)],
             " does not increase (row ", t - 1, " = ", ep.t_ns[static_cast<size_t>(t - 1)], ")");
  } else {
    ep.t_ns.resize(static_cast<size_t>(T));
    for (int64_t t = 0; t < T; ++t) ep.t_ns[static_cast<size_t>(t)] = static_cast<int64_t>(std::llround(t * 1e9 / src.fps()));
  }
  const char* sides[2] = {"left", "right"};
  PoseList* ee[2] = {&ep.T_world_ee_left, &ep.T_world_ee_right};
  ep.gripper.assign(static_cast<size_t>(2 * T), 0.f);
  CameraStream ego = src.camera("front_1", src.intrinsics("front_1"));
  if (src.platform() == "human") {
    ego.T_world_cam = src.poses("obs_head_pose");
    std::vector<uint8_t> tracked(static_cast<size_t>(2 * T), 1);
    for (int side = 0; side < 2; ++side) {
      const std::string key = std::string(sides[side]) + ".obs_keypoints";
      const std::vector<double> kp = src.rows(key, 3 * kKeypoints);
      ee[side]->assign(static_cast<size_t>(T), Pose::Identity());
      for (int64_t t = 0; t < T; ++t) {
        const double* row = &kp[static_cast<size_t>(t * 3 * kKeypoints)];
        std::optional<geo::SE3> grasp;
        if (auto hand = landmarks_from_keypoints(row, side == 0))
          grasp = geo::grasp_frame_from_hand(*hand, side == 0, options.hands.grasp_depth_m);
        if (!grasp) {
          tracked[static_cast<size_t>(2 * t + side)] = 0;
          continue;
        }
        (*ee[side])[static_cast<size_t>(t)] = grasp->matrix();
        ep.gripper[static_cast<size_t>(2 * t + side)] = static_cast<float>(
            geo::closure_from_tip_distance(tip_distance(row), options.hands.grip_open_m, options.hands.grip_closed_m));
      }
      hold_untracked(*ee[side], ep.gripper, side, tracked);
    }
    if (std::find(tracked.begin(), tracked.end(), 0) != tracked.end()) ep.tracked = tracked;
  } else {
    ego.T_world_cam = src.group().contains("obs_head_pose") ? src.poses("obs_head_pose") : PoseList(static_cast<size_t>(T), Pose::Identity());
    const std::array<geo::SE3, 2> T_base_cam = load_extrinsics(options.extrinsics);
    for (int side = 0; side < 2; ++side) {
      const std::string prefix = sides[side];
      const PoseList base_ee = src.poses(prefix + "." + options.robot_pose + "_ee_pose");
      const Pose cam_base = T_base_cam[static_cast<size_t>(side)].inverse().matrix();
      ee[side]->resize(static_cast<size_t>(T));
      for (int64_t t = 0; t < T; ++t)
        (*ee[side])[static_cast<size_t>(t)] = ego.T_world_cam[static_cast<size_t>(t)] * cam_base * base_ee[static_cast<size_t>(t)];
      std::string gripper_key;
      for (const char* name : {".gripper", ".obs_gripper", ".cmd_gripper"})
        if (gripper_key.empty() && src.group().contains(prefix + name)) gripper_key = prefix + name;
      if (gripper_key.empty()) fail(zarr_dir, ": no gripper array for the ", prefix, " arm (", prefix, ".gripper, .obs_gripper or .cmd_gripper)");
      const std::vector<double> g = src.rows(gripper_key, 1);
      for (int64_t t = 0; t < T; ++t) {
        const double v = g[static_cast<size_t>(t)];
        if (!std::isfinite(v)) fail(src.array_where(gripper_key), ": row ", t, " = ", v, " is not finite");
        ep.gripper[static_cast<size_t>(2 * t + side)] = static_cast<float>(
            std::clamp((v - options.gripper_open) / (options.gripper_closed - options.gripper_open), 0.0, 1.0));
      }
    }
    if (src.group().contains("left.obs_joints") && src.group().contains("right.obs_joints")) {
      const zarr::Array l = src.group().array("left.obs_joints"), r = src.group().array("right.obs_joints");
      const int64_t jl = l.shape().size() == 2 ? l.shape()[1] : 0, jr = r.shape().size() == 2 ? r.shape()[1] : 0;
      if (jl < 1 || jr < 1) fail(src.array_where("left.obs_joints"), ": joints must be [T, J] on both arms");
      const std::vector<double> ql = src.rows("left.obs_joints", jl), qr = src.rows("right.obs_joints", jr);
      ep.num_joints = static_cast<int>(jl + jr);
      ep.joints_q.resize(static_cast<size_t>(T * (jl + jr)));
      for (int64_t t = 0; t < T; ++t) {
        std::copy_n(&ql[static_cast<size_t>(t * jl)], jl, &ep.joints_q[static_cast<size_t>(t * (jl + jr))]);
        std::copy_n(&qr[static_cast<size_t>(t * jr)], jr, &ep.joints_q[static_cast<size_t>(t * (jl + jr) + jl)]);
      }
    }
    const std::pair<const char*, const char*> wrists[2] = {{"left_wrist", "wrist_left"}, {"right_wrist", "wrist_right"}};
    for (const auto& [source_name, name] : wrists)
      if (src.group().contains(std::string("images.") + source_name))
        ep.cameras[name] = src.camera(source_name, src.intrinsics(source_name));
  }
  ep.cameras["ego"] = std::move(ego);
  return ep;
}

}  // namespace

Episode read_egoverse_episode(const std::string& zarr_dir, const EgoverseImportOptions& options) {
  try {
    return read_episode_from(zarr_dir, options);
  } catch (const std::bad_alloc&) {
    fail(zarr_dir, ": out of memory importing the episode (lower --width/--height, or import fewer frames)");
  }
}

// ---- the batch import ----

EgoverseImportOptions EgoverseImportOptions::from_config(const Config& config) {
  EgoverseImportOptions o;
  const Config c = config.sub("import.egoverse");
  o.intrinsics = c.get<std::string>("intrinsics", o.intrinsics);
  o.extrinsics = c.get<std::string>("extrinsics", o.extrinsics);
  o.width = c.get<int>("width", o.width);
  o.height = c.get<int>("height", o.height);
  o.hands.grasp_depth_m = c.get<double>("grasp_depth_m", o.hands.grasp_depth_m);
  o.hands.grip_closed_m = c.get<double>("grip_closed_m", o.hands.grip_closed_m);
  o.hands.grip_open_m = c.get<double>("grip_open_m", o.hands.grip_open_m);
  o.gripper_open = c.get<double>("gripper_open", o.gripper_open);
  o.gripper_closed = c.get<double>("gripper_closed", o.gripper_closed);
  o.robot_pose = c.get<std::string>("robot_pose", o.robot_pose);
  o.compression = c.get<int>("compression", o.compression);
  return o;
}

std::string EgoverseImportSummary::to_string() const {
  std::ostringstream s;
  s << "episodes: " << episodes << " imported (" << human << " human, " << robot << " robot), " << skipped
    << " unchanged since a previous run and kept\n";
  s << "frames: " << frames << " written; human frames with a hand not tracked: left "
    << untracked_left << ", right " << untracked_right << "\n";
  if (seconds > 0)
    s << "time: " << format_duration(seconds) << " (" << (frames / seconds) << " frames/s, " << (episodes / seconds) << " episodes/s)\n";
  return s.str();
}

namespace {

void check_options(const EgoverseImportOptions& o) {
  if (o.out.empty()) fail("import-egoverse: --out is required");
  if (o.inputs.empty()) fail("import-egoverse: no --zarr input given");
  if (o.jobs < 0) fail("import-egoverse: --jobs = ", o.jobs, ", expected >= 0");
  if ((o.width > 0) != (o.height > 0) || o.width < 0 || o.height < 0)
    fail("import.egoverse.width/height = ", o.width, "/", o.height, ": give both (> 0) or neither (0)");
  if (o.compression < 0 || o.compression > 9) fail("import.egoverse.compression = ", o.compression, ", expected 0-9");
  if (o.gripper_open == o.gripper_closed)
    fail("import.egoverse.gripper_open = gripper_closed = ", o.gripper_open, ": they must differ");
  if (o.robot_pose != "obs" && o.robot_pose != "cmd") fail("import.egoverse.robot_pose = '", o.robot_pose, "', expected obs or cmd");
  if (!(o.hands.grip_open_m > o.hands.grip_closed_m))
    fail("import.egoverse.grip_open_m = ", o.hands.grip_open_m, " must exceed grip_closed_m = ", o.hands.grip_closed_m);
}

bool is_group(const std::string& dir) {
  const std::string meta = fs::join(dir, "zarr.json");
  if (!fs::exists(meta)) return false;
  try {
    const json node = json::parse(fs::read_text(meta));
    return node.is_object() && node.contains("node_type") && node["node_type"] == "group";
  } catch (const json::exception& e) {
    fail(meta, ": invalid JSON: ", e.what());
  }
}

// Episode folders named by the inputs: a group itself, or the *.zarr groups inside a folder.
std::vector<std::string> expand_inputs(const std::vector<std::string>& inputs) {
  std::vector<std::string> out;
  for (const auto& input : inputs) {
    if (!fs::is_directory(input)) fail(input, ": no such folder (expected an EgoVerse <episode>.zarr folder or a folder of them)");
    if (is_group(input)) {
      out.push_back(input);
      continue;
    }
    std::vector<std::string> found;
    for (const auto& item : std::filesystem::directory_iterator(input))
      if (item.is_directory() && item.path().extension() == ".zarr" && is_group(item.path().string()))
        found.push_back(item.path().string());
    if (found.empty()) fail(input, ": holds no <episode>.zarr group (zarr.json with node_type group)");
    std::sort(found.begin(), found.end());
    out.insert(out.end(), found.begin(), found.end());
  }
  return out;
}

std::string stem_of(const std::string& dir) {
  std::filesystem::path p(dir);
  while (p.has_parent_path() && p.filename().empty()) p = p.parent_path();
  std::string name = p.filename().string();
  if (name.size() > 5 && name.compare(name.size() - 5, 5, ".zarr") == 0) name.resize(name.size() - 5);
  return name;
}

// What an episode's input is: every file of its Zarr store, path and content (run/identity.h).
std::string input_fingerprint(const std::string& dir) { return run::folder_fingerprint(dir); }


json options_record(const EgoverseImportOptions& o) {
  return {{"intrinsics", o.intrinsics},
          {"intrinsics_file", o.intrinsics.empty() || o.intrinsics == "aria" ? "" : run::file_hash(o.intrinsics)},
          {"extrinsics", o.extrinsics},
          {"extrinsics_file", o.extrinsics.empty() || o.extrinsics == "identity" ? "" : run::file_hash(o.extrinsics)},
          {"width", o.width},
          {"height", o.height},
          {"grasp_depth_m", o.hands.grasp_depth_m},
          {"grip_closed_m", o.hands.grip_closed_m},
          {"grip_open_m", o.hands.grip_open_m},
          {"gripper_open", o.gripper_open},
          {"gripper_closed", o.gripper_closed},
          {"robot_pose", o.robot_pose},
          {"compression", o.compression}};
}

}  // namespace

EgoverseImportSummary import_egoverse(const EgoverseImportOptions& options) {
  check_options(options);
  const auto start = std::chrono::steady_clock::now();
  const std::vector<std::string> episodes = expand_inputs(options.inputs);
  std::map<std::string, std::string> stems;
  for (const auto& dir : episodes) {
    const std::string stem = stem_of(dir);
    auto [it, fresh] = stems.emplace(stem, dir);
    if (!fresh) fail(dir, ": episode name '", stem, "' also comes from ", it->second, "; episode names must be unique");
  }
  // Checked before anything is written, so a bad file names itself up front.
  (void)load_extrinsics(options.extrinsics);
  if (!options.intrinsics.empty()) (void)load_intrinsics(options.intrinsics, "front_1");

  // The output is never an input, inside one or holding one: --overwrite would delete what it reads.
  for (const auto& input : options.inputs) fs::check_output_apart(options.out, input);
  for (const auto& episode : episodes) fs::check_output_apart(options.out, episode);
  if (fs::exists(options.out) && !fs::is_directory(options.out)) fail(options.out, ": exists and is not a folder");
  // --overwrite imports afresh into a temporary sibling swapped in at the end (core/fs.h
  // AtomicPath), so the old dataset stays whole until the new one is (issue 46: it was deleted
  // before any input was read). Otherwise the import updates `out` in place, episode by episode.
  remove_stale_siblings(options.out);
  std::unique_ptr<fs::AtomicPath> staging;
  if (options.overwrite && fs::exists(options.out))
    staging = std::make_unique<fs::AtomicPath>(std::filesystem::absolute(options.out).lexically_normal().string());
  const std::string out = staging ? staging->tmp() : options.out;
  const std::string record_path = fs::join(out, "egoverse_import.json");
  const std::string manifest = fs::join(out, kManifestName);
  if (fs::exists(manifest) && !fs::exists(record_path))
    fail(out, ": holds a dataset not written by import-egoverse; choose another folder or pass --overwrite");
  // A folder holding nothing but an empty episodes/ is what an import that failed before its
  // record existed left: taken as empty.
  auto nothing_but_empty_episodes = [&] {
    std::error_code ec;
    for (const auto& item : std::filesystem::directory_iterator(out, ec))
      if (item.path().filename() != "episodes" || !std::filesystem::is_empty(item.path(), ec)) return false;
    return true;
  };
  if (fs::is_directory(out) && !fs::exists(record_path) && !nothing_but_empty_episodes())
    fail(out, ": is not empty and holds no import record (egoverse_import.json); choose another folder or pass --overwrite");
  fs::ensure_dir(fs::join(out, "episodes"));
  remove_stale_temporaries(out);
  remove_stale_temporaries(fs::join(out, "episodes"));

  const json options_now = options_record(options);
  // Version 2: episodes carry the success and seed export-egoverse keeps (attributes.egowam).
  constexpr int kRecordVersion = 2;
  json record = {{"format", "egowam-egoverse-import"}, {"version", kRecordVersion}, {"options", options_now},
                 {"episodes", json::object()}};
  if (fs::exists(record_path)) {
    json old;
    try {
      old = json::parse(fs::read_text(record_path));
    } catch (const json::exception& e) {
      fail(record_path, ": invalid JSON: ", e.what(), " (remove it, or pass --overwrite)");
    }
    if (!old.is_object() || !old.contains("episodes") || !old["episodes"].is_object())
      fail(record_path, ": not an import record (remove it, or pass --overwrite)");
    if (old.value("version", 0) != kRecordVersion) {
      log_info(out, ": imported by an older import-egoverse (record version ", old.value("version", 0), ", now ",
               kRecordVersion, "): every episode is imported again");
    } else if (old.value("options", json()) != options_now) {
      log_info(out, ": import options changed since the previous run (", old.value("options", json()).dump(), " -> ",
               options_now.dump(), "): every episode is imported again");
    } else {
      record["episodes"] = old["episodes"];
    }
  }
  // The dataset is about to change: no manifest until it is whole again, and the record first,
  // so a run that fails in its first episode leaves a folder its rerun takes up (issue 46).
  std::error_code ec;
  std::filesystem::remove(manifest, ec);
  fs::write_text_atomic(record_path, record.dump(2) + "\n");

  EgoverseImportSummary summary;
  std::vector<std::string> fingerprints(episodes.size());
  std::vector<size_t> todo;
  for (size_t i = 0; i < episodes.size(); ++i) {
    fingerprints[i] = input_fingerprint(episodes[i]);
    const std::string stem = stem_of(episodes[i]);
    const json& done = record["episodes"].contains(stem) ? record["episodes"][stem] : json();
    if (done.is_object() && done.contains("fingerprint") && done["fingerprint"] == fingerprints[i] &&
        done.contains("file") && done["file"].is_string() && fs::exists(fs::join(out, done["file"].get<std::string>())))
      ++summary.skipped;
    else
      todo.push_back(i);
  }
  if (summary.skipped > 0) log_info(out, ": ", summary.skipped, " episodes unchanged since the previous run, kept");

  std::mutex mutex;
  Progress progress("import-egoverse", static_cast<int64_t>(todo.size()), "episodes");
  parallel_for(todo.size(), options.jobs, [&](size_t k) {
    const size_t i = todo[k];
    const std::string stem = stem_of(episodes[i]);
    const Episode ep = read_egoverse_episode(episodes[i], options);
    const std::string file = "episodes/" + stem + ".h5";
    WriteOptions write;
    write.compression = options.compression;
    write_episode(fs::join(out, file), ep, write);
    int64_t untracked[2] = {0, 0};
    for (size_t t = 0; t < ep.tracked.size(); ++t) untracked[t % 2] += ep.tracked[t] == 0;
    std::lock_guard<std::mutex> lock(mutex);
    record["episodes"][stem] = {{"input", std::filesystem::absolute(episodes[i]).string()},
                                {"fingerprint", fingerprints[i]},
                                {"file", file}};
    fs::write_text_atomic(record_path, record.dump(2) + "\n");
    ++summary.episodes;
    ++(ep.meta.embodiment == "human" ? summary.human : summary.robot);
    summary.frames += ep.length();
    summary.untracked_left += untracked[0];
    summary.untracked_right += untracked[1];
    progress.tick(1, stem);
  });
  progress.finish();

  // The manifest, in input order, from the files themselves.
  std::vector<EpisodeEntry> entries;
  for (const auto& dir : episodes) {
    const std::string file = record["episodes"][stem_of(dir)]["file"].get<std::string>();
    EpisodeEntry e;
    e.dataset_dir = out;
    e.file = file;
    e.path = fs::join(out, file);
    int64_t length = 0;
    const EpisodeMeta meta = read_episode_meta(e.path, &length);
    e.embodiment = meta.embodiment;
    e.task = meta.task;
    e.scene = meta.scene;
    e.length = length;
    e.fps = meta.fps;
    e.success = meta.success;
    entries.push_back(e);
  }
  write_manifest(out, "egoverse", entries);
  (void)Dataset::open(out);  // what was written reads back as a dataset
  if (staging) staging->commit();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace egowam::importers
