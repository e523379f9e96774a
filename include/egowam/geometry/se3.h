#pragma once
// Rigid transforms SE(3). SE3 T_a_b maps points in frame b to frame a: p_a = T_a_b * p_b.
// Frames go in variable names (T_world_cam, T_cam_ee). egowam::Pose (io/episode.h) is the
// 4x4 homogeneous form; SE3::from_matrix validates it.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

#include "egowam/geometry/rotation.h"

namespace egowam::geo {

struct SE3 {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // rotation
  Eigen::Vector3d t = Eigen::Vector3d::Zero();      // translation, metres

  SE3() = default;
  SE3(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation) : R(rotation), t(translation) {}
  SE3(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation);

  static SE3 identity() { return SE3(); }
  /// From a 4x4 homogeneous matrix, validated with check_pose (throws naming `context`).
  static SE3 from_matrix(const Eigen::Matrix4d& T, const std::string& context, double tol = kRotationTol);
  /// From a 4x4 matrix without validation (for matrices the library built itself).
  static SE3 from_matrix_unchecked(const Eigen::Matrix4d& T);
  /// The 4x4 homogeneous matrix.
  Eigen::Matrix4d matrix() const;
  /// Rotation as a unit quaternion (canonical, w >= 0).
  Eigen::Quaterniond quat() const;

  SE3 inverse() const;
  /// Composition: (T_a_b * T_b_c) = T_a_c.
  SE3 operator*(const SE3& other) const;
  /// Applies the transform to a point: p_a = T_a_b * p_b.
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return R * p + t; }
  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return R * p + t; }
  /// Applies only the rotation (for directions and velocities).
  Eigen::Vector3d rotate(const Eigen::Vector3d& v) const { return R * v; }
};

/// a^-1 * b: the pose of b expressed in a's frame (T_world_a, T_world_b -> T_a_b).
SE3 relative(const SE3& a, const SE3& b);

/// Inverse of a rigid 4x4 transform (R^T, -R^T t); the input is not validated.
Eigen::Matrix4d inverse_rigid(const Eigen::Matrix4d& T);

/// Throws egowam::Error naming `context` (e.g. "ep.h5: pose/left/T_world_ee[17]") when T has
/// a non-finite entry, a last row other than [0 0 0 1] (beyond tol), a non-orthonormal
/// rotation or det != 1 beyond tol.
void check_pose(const Eigen::Matrix4d& T, const std::string& context, double tol = kRotationTol);

/// Angle (radians) of the rotation between a and b, and the distance between their origins.
double rotation_distance(const SE3& a, const SE3& b);
double translation_distance(const SE3& a, const SE3& b);

}  // namespace egowam::geo
