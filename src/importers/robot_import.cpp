#include "egowam/importers/robot_import.h"

#include <mujoco/mujoco.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/io/import/csv.h"
#include "egowam/sim/mujoco_handle.h"
#include "egowam/importers/episode_batch.h"

namespace egowam::importers {

using namespace io;  // the episode store and dataset folders it writes
using namespace io::import;  // the formats it reads

namespace stdfs = std::filesystem;

// ---- options ----------------------------------------------------------------------------

namespace {
RobotArmSpec arm_from_config(const Config& c, RobotArmSpec arm) {
  arm.joints = c.get<std::vector<std::string>>("joints", arm.joints);
  arm.ee = c.get<std::string>("ee", arm.ee);
  const auto off = c.get<std::vector<double>>("ee_offset", {arm.ee_offset.x(), arm.ee_offset.y(), arm.ee_offset.z()});
  if (off.size() != 3) fail(c.source(), ": config key 'ee_offset' has ", off.size(), " values, expected [x, y, z]");
  arm.ee_offset = Eigen::Vector3d(off[0], off[1], off[2]);
  arm.gripper_column = c.get<std::string>("gripper_column", arm.gripper_column);
  return arm;
}
}  // namespace

RobotImportOptions RobotImportOptions::from_config(const Config& config) {
  RobotImportOptions o;
  const Config c = config.sub("import.robot");
  o.frame = c.get<std::string>("frame", o.frame);
  o.width = c.get<int>("width", o.width);
  o.height = c.get<int>("height", o.height);
  o.compression = c.get<int>("compression", o.compression);
  o.left = arm_from_config(c.sub("left"), o.left);
  o.right = arm_from_config(c.sub("right"), o.right);
  return o;
}

std::string RobotImportSummary::to_string() const {
  std::ostringstream s;
  s << "robot episodes: " << episodes.size() << ", frames: " << frames << ", cameras:";
  for (const auto& c : cameras) s << " " << c;
  s << "\n";
  for (const auto& e : episodes) s << "  " << e << "\n";
  return s.str();
}

// ---- kinematics -------------------------------------------------------------------------

struct ModelKinematics::Impl {
  std::string path;
  sim::ModelPtr model;
  sim::DataPtr data;
};

ModelKinematics::ModelKinematics(const std::string& model_path) {
  auto impl = std::make_unique<Impl>();
  impl->path = model_path;
  if (!fs::exists(model_path)) fail(model_path, ": no such model file (MJCF or URDF)");
  char error[1024] = {0};
  impl->model.reset(mj_loadXML(model_path.c_str(), nullptr, error, sizeof(error)));
  if (!impl->model) {
    std::string msg(error);
    std::replace(msg.begin(), msg.end(), '\n', ' ');
    fail(model_path, ": MuJoCo cannot load the model: ", msg);
  }
  impl->data = sim::make_data(impl->model.get());
  mj_kinematics(impl->model.get(), impl->data.get());
  impl_ = std::move(impl);
}

ModelKinematics::~ModelKinematics() = default;

int ModelKinematics::joint_address(const std::string& joint) const {
  const int id = mj_name2id(impl_->model.get(), mjOBJ_JOINT, joint.c_str());
  if (id < 0) fail(impl_->path, ": model has no joint '", joint, "'");
  const int type = impl_->model->jnt_type[id];
  if (type != mjJNT_HINGE && type != mjJNT_SLIDE)
    fail(impl_->path, ": joint '", joint, "' is not a hinge or slide joint");
  return impl_->model->jnt_qposadr[id];
}

void ModelKinematics::set(const std::vector<int>& addresses, const std::vector<double>& q) {
  for (size_t i = 0; i < addresses.size(); ++i) impl_->data->qpos[addresses[i]] = q[i];
  mj_kinematics(impl_->model.get(), impl_->data.get());
}

geo::SE3 ModelKinematics::pose(const std::string& element, const Eigen::Vector3d& offset) const {
  const mjtNum* p = nullptr;
  const mjtNum* R = nullptr;
  int id = mj_name2id(impl_->model.get(), mjOBJ_SITE, element.c_str());
  if (id >= 0) {
    p = impl_->data->site_xpos + 3 * id;
    R = impl_->data->site_xmat + 9 * id;
  } else {
    id = mj_name2id(impl_->model.get(), mjOBJ_BODY, element.c_str());
    if (id < 0) fail(impl_->path, ": model has no site or body '", element, "' (end effector)");
    p = impl_->data->xpos + 3 * id;
    R = impl_->data->xmat + 9 * id;
  }
  Eigen::Matrix3d rot;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rot(r, c) = R[3 * r + c];  // MuJoCo matrices are row-major
  const geo::SE3 T(rot, Eigen::Vector3d(p[0], p[1], p[2]));
  return T * geo::SE3(Eigen::Matrix3d::Identity(), offset);
}

// ---- camera file ------------------------------------------------------------------------

namespace {
using nlohmann::json;

template <int R, int C>
Eigen::Matrix<double, R, C> read_matrix(const json& v, const std::string& where) {
  if (!v.is_array() || v.size() != R) fail(where, ": expected ", R, " rows of ", C, " numbers, got '", v.dump(), "'");
  Eigen::Matrix<double, R, C> M;
  for (int r = 0; r < R; ++r) {
    if (!v[r].is_array() || v[r].size() != C) fail(where, ": row ", r, " is not ", C, " numbers: '", v[r].dump(), "'");
    for (int c = 0; c < C; ++c) {
      if (!v[r][c].is_number()) fail(where, ": [", r, "][", c, "] = '", v[r][c].dump(), "' is not a number");
      M(r, c) = v[r][c].get<double>();
      if (!std::isfinite(M(r, c))) fail(where, ": [", r, "][", c, "] is not finite");
    }
  }
  return M;
}

struct CameraFile {
  geo::SE3 T_world_cam;  // ego, model world frame
  std::map<std::string, Eigen::Matrix3d> K;
};

CameraFile read_camera_file(const std::string& path) {
  json j;
  try {
    j = json::parse(fs::read_text(path));
  } catch (const json::exception& e) {
    fail(path, ": not valid JSON (", e.what(), ")");
  }
  CameraFile out;
  if (!j.is_object() || !j.contains("ego")) fail(path, ": missing key 'ego'");
  const json& ego = j["ego"];
  if (ego.contains("T_world_cam")) {
    out.T_world_cam = geo::SE3::from_matrix(read_matrix<4, 4>(ego["T_world_cam"], path + ": key 'ego.T_world_cam'"),
                                            path + ": key 'ego.T_world_cam'");
  } else if (ego.contains("T_cam_world")) {
    out.T_world_cam = geo::SE3::from_matrix(read_matrix<4, 4>(ego["T_cam_world"], path + ": key 'ego.T_cam_world'"),
                                            path + ": key 'ego.T_cam_world'")
                          .inverse();
  } else {
    fail(path, ": missing key 'ego.T_world_cam' (or 'ego.T_cam_world')");
  }
  for (const char* name : {"ego", "wrist_left", "wrist_right"}) {
    if (!j.contains(name)) continue;
    const std::string key = std::string(name) + ".K";
    if (!j[name].contains("K")) fail(path, ": missing key '", key, "'");
    Eigen::Matrix3d K = read_matrix<3, 3>(j[name]["K"], path + ": key '" + key + "'");
    if (!(K(0, 0) > 0) || !(K(1, 1) > 0)) fail(path, ": key '", key, "' has focal lengths ", K(0, 0), ", ", K(1, 1));
    out.K[name] = K;
  }
  return out;
}

Eigen::Matrix3d scale_K(const Eigen::Matrix3d& K, double sx, double sy) {
  Eigen::Matrix3d S = K;
  S(0, 0) *= sx;
  S(0, 1) *= sx;
  S(0, 2) = (K(0, 2) + 0.5) * sx - 0.5;
  S(1, 1) *= sy;
  S(1, 2) = (K(1, 2) + 0.5) * sy - 0.5;
  return S;
}

}  // namespace

// ---- import -----------------------------------------------------------------------------

Episode robot_log_episode(const std::string& log, const RobotImportOptions& o) {
  if (o.model.empty()) fail_usage("import-robot: --mjcf or --urdf is required");
  if (o.cameras.empty()) fail_usage("import-robot: --camera-extrinsics is required");
  if (o.frame != "camera" && o.frame != "model")
    fail("import.robot.frame = '", o.frame, "', expected 'camera' or 'model'");

  const CameraFile cams = read_camera_file(o.cameras);
  ModelKinematics kin(o.model);
  const RobotArmSpec* arms[2] = {&o.left, &o.right};
  std::vector<int> addresses;
  std::vector<std::string> joint_names;
  for (const RobotArmSpec* arm : arms)
    for (const auto& j : arm->joints) {
      addresses.push_back(kin.joint_address(j));
      joint_names.push_back(j);
    }
  // Fail early on a missing end effector.
  for (const RobotArmSpec* arm : arms) kin.pose(arm->ee, arm->ee_offset);

  CsvReader csv(log);
  const int c_t = csv.column("t_ns");
  const std::vector<int> c_q = csv.columns(joint_names);
  const int c_g[2] = {csv.column(o.left.gripper_column), csv.column(o.right.gripper_column)};
  struct ImageColumn {
    std::string camera;
    int col;
  };
  std::vector<ImageColumn> image_cols = {{"ego", csv.column("ego_image")}};
  for (const char* name : {"wrist_left", "wrist_right"})
    if (csv.has_column(std::string(name) + "_image")) image_cols.push_back({name, csv.column(std::string(name) + "_image")});
  const std::string log_dir = stdfs::path(log).parent_path().string();

  const geo::SE3 T_cam_world = cams.T_world_cam.inverse();
  Episode ep;
  ep.meta.embodiment = "robot";
  ep.meta.task = o.task;
  ep.meta.scene = o.scene;
  ep.meta.success = o.success;
  ep.meta.source = "robot-log";
  ep.num_joints = static_cast<int>(joint_names.size());
  std::vector<double> q(joint_names.size());
  int64_t prev_line = 0;
  while (csv.next()) {
    const int64_t t = csv.integer(c_t);
    if (prev_line > 0 && t <= ep.t_ns.back())
      fail(csv.where(c_t), ": timestamp ", t, " ns is not after ", ep.t_ns.back(), " ns of line ", prev_line,
           " (timestamps must increase)");
    prev_line = csv.line();
    ep.t_ns.push_back(t);
    for (size_t j = 0; j < q.size(); ++j) q[j] = csv.number(c_q[j]);
    ep.joints_q.insert(ep.joints_q.end(), q.begin(), q.end());
    kin.set(addresses, q);
    for (int k = 0; k < 2; ++k) {
      const geo::SE3 T_model_ee = kin.pose(arms[k]->ee, arms[k]->ee_offset);
      const geo::SE3 T = o.frame == "camera" ? T_cam_world * T_model_ee : T_model_ee;
      (k == 0 ? ep.T_world_ee_left : ep.T_world_ee_right).push_back(T.matrix());
      const double g = csv.number(c_g[k]);
      if (g < 0 || g > 1) fail(csv.where(c_g[k]), ": gripper ", g, " outside [0, 1] (0 open, 1 closed)");
      ep.gripper.push_back(static_cast<float>(g));
    }
    // Images: decoded, resized, RGB.
    for (const auto& ic : image_cols) {
      const std::string rel = csv.text(ic.col);
      if (rel.empty()) fail(csv.where(ic.col), ": empty image path (frame without an image)");
      const std::string path = stdfs::path(rel).is_absolute() ? rel : fs::join(log_dir, rel);
      cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
      if (img.empty()) fail(csv.where(ic.col), ": ", path, ": unreadable image");
      CameraStream& cam = ep.cameras[ic.camera];
      const int w = o.width > 0 ? o.width : img.cols, h = o.height > 0 ? o.height : img.rows;
      if (cam.width == 0) {
        cam.width = w;
        cam.height = h;
        const auto it = cams.K.find(ic.camera);
        if (it == cams.K.end()) fail(o.cameras, ": missing key '", ic.camera, ".K' (the log has ", ic.camera, " images)");
        cam.K = scale_K(it->second, static_cast<double>(w) / img.cols, static_cast<double>(h) / img.rows);
        cam.T_world_cam.clear();
      } else if (w != cam.width || h != cam.height) {
        fail(csv.where(ic.col), ": ", path, ": image is ", img.cols, "x", img.rows, ", earlier ones differ");
      }
      if (img.cols != w || img.rows != h) cv::resize(img, img, cv::Size(w, h), 0, 0, cv::INTER_AREA);
      cv::cvtColor(img, img, cv::COLOR_BGR2RGB);
      cam.rgb.insert(cam.rgb.end(), img.data, img.data + static_cast<size_t>(w) * h * 3);
      if (ic.camera == "ego")
        cam.T_world_cam.push_back(o.frame == "camera" ? Pose::Identity().eval() : cams.T_world_cam.matrix());
    }
  }
  if (ep.t_ns.size() < 2) fail(log, ": ", ep.t_ns.size(), " rows, an episode needs at least 2");
  std::vector<int64_t> dt;
  for (size_t i = 1; i < ep.t_ns.size(); ++i) dt.push_back(ep.t_ns[i] - ep.t_ns[i - 1]);
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  ep.meta.fps = 1e9 / static_cast<double>(dt[dt.size() / 2]);

  return ep;
}

RobotImportSummary import_robot(const RobotImportOptions& o) {
  if (o.logs.empty()) fail_usage("import-robot: --log is required");
  if (o.out.empty()) fail_usage("import-robot: --out is required");
  RobotImportSummary summary;
  for (const auto& input : o.logs) fs::check_output_apart(o.out, input);
  for (const auto& input : {o.model, o.cameras}) fs::check_output_apart(o.out, input);
  EpisodeBatch batch(o.out, "robot-log", o.compression, o.overwrite);
  Progress progress("import-robot", static_cast<int64_t>(o.logs.size()), "log");
  for (const auto& log : o.logs) {
    const Episode ep = robot_log_episode(log, o);
    if (summary.episodes.empty())
      for (const auto& [name, cam] : ep.cameras) summary.cameras.push_back(name);
    summary.frames += ep.length();
    summary.episodes.push_back(batch.add(ep));
    progress.tick(1);
  }
  batch.commit();
  progress.finish();
  return summary;
}

}  // namespace egowam::importers
