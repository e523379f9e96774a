#include "egowam/sim/demonstrators/trajectory.h"

#include <Eigen/Geometry>
#include <algorithm>

#include "egowam/geometry/interpolate.h"

namespace egowam::sim {

Eigen::Matrix4d interpolate_pose(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b, double s) {
  const Eigen::Quaterniond qa(Eigen::Matrix3d(a.block<3, 3>(0, 0))), qb(Eigen::Matrix3d(b.block<3, 3>(0, 0)));
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 3>(0, 0) = qa.slerp(s, qb).toRotationMatrix();
  T.block<3, 1>(0, 3) = (1.0 - s) * a.block<3, 1>(0, 3) + s * b.block<3, 1>(0, 3);
  return T;
}

void Trajectory::add(double duration_s, const Eigen::Matrix4d& pose, double grip) {
  keys_.push_back({end_s() + duration_s, pose, grip});
}

void Trajectory::sample(double t, Eigen::Matrix4d& pose, double& grip) const {
  if (keys_.empty()) return;
  if (t <= keys_.front().t_s) {
    pose = keys_.front().pose;
    grip = keys_.front().grip;
    return;
  }
  for (size_t i = 1; i < keys_.size(); ++i) {
    if (t <= keys_[i].t_s) {
      const Keyframe &a = keys_[i - 1], &b = keys_[i];
      const double s = geo::min_jerk((t - a.t_s) / std::max(1e-9, b.t_s - a.t_s));
      pose = interpolate_pose(a.pose, b.pose, s);
      grip = (1.0 - s) * a.grip + s * b.grip;
      return;
    }
  }
  pose = keys_.back().pose;
  grip = keys_.back().grip;
}

}  // namespace egowam::sim
