#include "egowam/geometry/se3.h"

#include <cmath>

#include "egowam/core/error.h"
#include "egowam/geometry/quaternion.h"

namespace egowam::geo {

SE3::SE3(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
    : R(rotation.normalized().toRotationMatrix()), t(translation) {}

SE3 SE3::from_matrix(const Eigen::Matrix4d& T, const std::string& context, double tol) {
  check_pose(T, context, tol);
  return from_matrix_unchecked(T);
}

SE3 SE3::from_matrix_unchecked(const Eigen::Matrix4d& T) {
  return SE3(T.topLeftCorner<3, 3>(), T.topRightCorner<3, 1>());
}

Eigen::Matrix4d SE3::matrix() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}

Eigen::Quaterniond SE3::quat() const { return quat_from_rotation(R); }

SE3 SE3::inverse() const {
  const Eigen::Matrix3d Rt = R.transpose();
  return SE3(Rt, -(Rt * t));
}

SE3 SE3::operator*(const SE3& other) const { return SE3(R * other.R, R * other.t + t); }

SE3 relative(const SE3& a, const SE3& b) {
  const Eigen::Matrix3d Rt = a.R.transpose();
  return SE3(Rt * b.R, Rt * (b.t - a.t));
}

void check_pose(const Eigen::Matrix4d& T, const std::string& context, double tol) {
  if (!T.allFinite()) fail(context, ": pose has a non-finite entry (NaN or inf)");
  const Eigen::RowVector4d last = T.row(3);
  const double row_err = (last - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff();
  if (row_err > tol) {
    fail(context, ": pose last row is [", last(0), " ", last(1), " ", last(2), " ", last(3),
         "], expected [0 0 0 1]");
  }
  check_rotation(T.topLeftCorner<3, 3>(), context, tol);
}

double rotation_distance(const SE3& a, const SE3& b) {
  return axis_angle_from_rotation(a.R.transpose() * b.R).norm();
}

double translation_distance(const SE3& a, const SE3& b) { return (a.t - b.t).norm(); }

Eigen::Matrix4d inverse_rigid(const Eigen::Matrix4d& T) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<3, 3>() = T.topLeftCorner<3, 3>().transpose();
  inv.topRightCorner<3, 1>() = -T.topLeftCorner<3, 3>().transpose() * T.topRightCorner<3, 1>();
  return inv;
}

}  // namespace egowam::geo
