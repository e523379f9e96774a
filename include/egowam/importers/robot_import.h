#pragma once
// `egowam import-robot`: a teleoperation log -> one robot episode, with end-effector poses
// from forward kinematics (MuJoCo, of the given MJCF or URDF) expressed in the frame of the
// static ego camera.
//
// Each log becomes one episode; all logs of one call go into one new dataset folder.
// Log format (CSV, one row per camera frame; extra columns ignored):
//   t_ns                           int64, strictly increasing (ns, robot clock)
//   <joint name> ...               joint angles (rad) of every configured joint, named as in
//                                  the model (defaults: left_j1..left_j6, right_j1..right_j6)
//   gripper_left, gripper_right    gripper command in [0, 1], 0 open, 1 closed
//   ego_image                      image path relative to the CSV's folder
//   wrist_left_image, wrist_right_image   optional wrist-camera images
//
// Camera file (JSON): {"ego": {"T_world_cam" | "T_cam_world": 4x4 rows, "K": 3x3 rows},
//   "wrist_left": {"K": 3x3}, "wrist_right": {"K": 3x3}}; `world` is the model's world frame,
//   K describes the images as stored in the log (rescaled when images are resized).
//
// Output frame (`frame`): "camera" (default) stores T_world_cam = I and
// T_world_ee = T_cam_world * T_model_ee, i.e. the episode's world is the ego camera;
// "model" keeps the model's world frame and stores the camera's extrinsics as T_world_cam.
#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "egowam/core/config.h"
#include "egowam/geometry/se3.h"
#include "egowam/io/episode.h"

namespace egowam::importers {

/// One arm: its joints (model joint names = CSV column names), its end-effector element
/// (a site, else a body) with an optional offset in that element's frame, its gripper column.
struct RobotArmSpec {
  std::vector<std::string> joints;
  std::string ee;
  Eigen::Vector3d ee_offset = Eigen::Vector3d::Zero();
  std::string gripper_column;
};

struct RobotImportOptions {
  std::vector<std::string> logs;  // CSV logs, one episode each
  std::string model;        // MJCF or URDF
  std::string cameras;      // the camera (extrinsics) JSON
  std::string out;          // new dataset folder (io/dataset.h)
  bool overwrite = false;   // replace an existing `out`
  std::string task, scene;
  int success = -1;
  std::string frame = "camera";  // "camera" or "model"
  int width = 0, height = 0;     // output image size; 0: as stored
  RobotArmSpec left{{"left_j1", "left_j2", "left_j3", "left_j4", "left_j5", "left_j6"}, "left_ee", {0, 0, 0},
                    "gripper_left"};
  RobotArmSpec right{{"right_j1", "right_j2", "right_j3", "right_j4", "right_j5", "right_j6"}, "right_ee", {0, 0, 0},
                     "gripper_right"};
  int compression = 4;

  /// Reads `import.robot.*` from `config`; absent keys keep the defaults above.
  static RobotImportOptions from_config(const Config& config);
};

struct RobotImportSummary {
  int64_t frames = 0;                 // over all logs
  std::vector<std::string> cameras;   // of the first log
  std::vector<std::string> episodes;  // paths written, one per log
  std::string to_string() const;
};

/// Forward kinematics of a MuJoCo model (MJCF or URDF file): T_world_ee of named elements.
class ModelKinematics {
 public:
  /// Loads the model; throws naming the file with MuJoCo's message when it does not compile.
  explicit ModelKinematics(const std::string& model_path);
  ~ModelKinematics();
  ModelKinematics(const ModelKinematics&) = delete;
  ModelKinematics& operator=(const ModelKinematics&) = delete;

  /// qpos address of a hinge/slide joint; throws naming the model and joint when absent.
  int joint_address(const std::string& joint) const;
  /// Sets joint positions (addresses from joint_address) and runs the kinematics.
  void set(const std::vector<int>& addresses, const std::vector<double>& q);
  /// Pose of a site (or, when no site has that name, a body) after set(), times an offset.
  geo::SE3 pose(const std::string& element, const Eigen::Vector3d& offset = Eigen::Vector3d::Zero()) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;  // the model and data, MuJoCo's handles owned (sim/mujoco_handle.h)
};

/// One log -> one episode (not written); throws egowam::Error naming file, row and column.
Episode robot_log_episode(const std::string& log, const RobotImportOptions& options);
/// Runs the import of every log into one new dataset; nothing is written on any error.
RobotImportSummary import_robot(const RobotImportOptions& options);

}  // namespace egowam::importers
