#pragma once
// A keyframed pose + gripper trajectory: minimum-jerk timing between keyframes, linear
// position and slerped orientation along each segment.
#include <Eigen/Core>

#include <vector>

namespace egowam::sim {

struct Keyframe {
  double t_s = 0;
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  // T_world_target
  double grip = 0;                                      // 0 open, 1 closed
};

class Trajectory {
 public:
  /// Appends a keyframe `duration_s` after the last one (the first sits at `duration_s`).
  void add(double duration_s, const Eigen::Matrix4d& pose, double grip);
  /// Pose and grip at time t (held constant before the first and after the last keyframe).
  void sample(double t_s, Eigen::Matrix4d& pose, double& grip) const;
  double end_s() const { return keys_.empty() ? 0.0 : keys_.back().t_s; }
  const std::vector<Keyframe>& keys() const { return keys_; }

 private:
  std::vector<Keyframe> keys_;
};

/// Interpolates two poses (position lerp, rotation slerp) at fraction s in [0, 1].
Eigen::Matrix4d interpolate_pose(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b, double s);

}  // namespace egowam::sim
