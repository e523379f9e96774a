#pragma once
// Evaluation API for policies: reset(task, split, seed) -> observation; step(action chunk in
// the ego-camera frame) -> observation; stage reached, normalised score and success.
//
// Action layout per step (data/action_chunk.h, 14-D "ypr"): [left xyz(3), left yaw pitch
// roll(3), left gripper, right xyz(3), right ypr(3), right gripper], poses of the robot's
// eef_link in the ego camera frame (OpenCV convention) at the time of the observation,
// R = Rz(yaw) Ry(pitch) Rx(roll), grippers 0 open .. 1 closed. Step i (1..k) of a chunk is
// the target at t + (i / k) * horizon.
#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "egowam/sim/recorder.h"
#include "egowam/sim/simulation.h"

namespace egowam::sim {

inline constexpr int kActionDims = 14;

struct Observation {
  int64_t frame = 0;
  double t_s = 0;
  int height = 0, width = 0;
  std::vector<uint8_t> ego_rgb;          // [H, W, 3]
  std::vector<uint8_t> wrist_left_rgb;   // [H, W, 3] (empty when wrist views are off)
  std::vector<uint8_t> wrist_right_rgb;  // [H, W, 3]
  Eigen::Matrix4d T_world_cam = Eigen::Matrix4d::Identity();  // ego camera, OpenCV convention
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  std::array<Eigen::Matrix4d, 2> T_cam_ee;  // left, right eef_link in the ego frame
  std::array<double, 2> gripper = {0, 0};
  Vector12d joints = Vector12d::Zero();
  /// The current poses and grippers in the 14-D action layout.
  std::array<float, kActionDims> proprio() const;
};

struct EnvOptions {
  /// Observation images are image_size x image_size. Default: 64.
  int image_size = 64;
  /// Render the wrist cameras. Default: true.
  bool wrist = true;
  /// Control rate. Default: 30.
  double fps = 30.0;
  /// Episode time limit in seconds. Default: 20.
  double max_duration_s = 20.0;
  /// Object placement range scale of reset(task, split, seed) (EpisodeSpec::placement).
  double placement = 1.0;
};

class SimEnv {
 public:
  explicit SimEnv(EnvOptions options = {});
  ~SimEnv();

  /// Starts evaluation episode `seed` of `split` ("id" | "wild" | "ood"; see split_episode()).
  Observation reset(const std::string& task, const std::string& split, uint64_t seed);
  /// Starts the episode described by `spec` (robot embodiment).
  Observation reset(const EpisodeSpec& spec);
  /// Executes `chunk` ([k, 14] row-major, ego frame at the current observation) by
  /// interpolating its targets over the control steps of `execute_s` seconds (<= horizon_s;
  /// <= 0: the whole horizon). Returns the observation after the last control step.
  Observation step(const std::vector<float>& chunk, int k, double horizon_s, double execute_s = 0);

  int stage() const;
  double score() const;
  bool success() const;
  /// The physics went unstable (World::unstable): the episode is over, a failure.
  bool unstable() const;
  /// Task completed, physics unstable, or time limit reached.
  bool done() const;
  std::vector<std::string> stage_names() const;
  Simulation& simulation();
  /// An action step (14 values) from two ego-frame poses and grippers.
  static std::array<float, kActionDims> encode(const std::array<Eigen::Matrix4d, 2>& T_cam_ee,
                                               const std::array<double, 2>& gripper);

 private:
  Observation observe();
  EnvOptions options_;
  std::unique_ptr<Simulation> sim_;
  std::array<Eigen::Matrix4d, 2> last_target_;  // world frame
  std::array<double, 2> last_grip_ = {0, 0};
};

}  // namespace egowam::sim
