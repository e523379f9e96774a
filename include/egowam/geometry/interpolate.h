#pragma once
// Interpolation of rotations and rigid poses: slerp along the shortest arc (double cover
// aware) and pose interpolation (slerp for rotation, linear for translation).
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "egowam/geometry/se3.h"

namespace egowam::geo {

/// Spherical linear interpolation between unit quaternions, alpha in [0, 1] (values outside
/// extrapolate along the same arc). Takes the shorter arc: when dot(a, b) < 0 it interpolates
/// towards -b, so nearly antipodal quaternions (the same rotation, nearly) give a tiny
/// rotation, not a full turn. Nearly identical inputs fall back to normalised lerp.
/// The result is canonical (w >= 0).
Eigen::Quaterniond slerp(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double alpha);
/// slerp on rotation matrices.
Eigen::Matrix3d slerp(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b, double alpha);
/// The minimum-jerk time scaling 10s^3 - 15s^4 + 6s^5 of s clamped to [0, 1]: 0 -> 0, 1 -> 1,
/// zero velocity and acceleration at both ends.
double min_jerk(double s);

/// Pose interpolation: rotation by slerp, translation linear; alpha = 0 -> a, 1 -> b.
SE3 interpolate(const SE3& a, const SE3& b, double alpha);

}  // namespace egowam::geo
