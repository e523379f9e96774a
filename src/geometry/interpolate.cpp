#include "egowam/geometry/interpolate.h"

#include <algorithm>

#include <cmath>

#include "egowam/geometry/quaternion.h"

namespace egowam::geo {

Eigen::Quaterniond slerp(const Eigen::Quaterniond& a_in, const Eigen::Quaterniond& b_in, double alpha) {
  const Eigen::Quaterniond a = a_in.normalized();
  Eigen::Vector4d va = a.coeffs(), vb = b_in.normalized().coeffs();
  // Shorter arc: b and -b are the same rotation.
  double dot = va.dot(vb);
  if (dot < 0) {
    vb = -vb;
    dot = -dot;
  }
  // Half-angle between a and b, from atan2 (accurate at 0 where acos is not).
  const double theta = std::atan2((vb - dot * va).norm(), dot);
  Eigen::Vector4d v;
  if (theta < 1e-6) {
    // Nearly identical: normalised lerp differs from slerp by O(theta^3).
    v = ((1.0 - alpha) * va + alpha * vb).normalized();
  } else {
    const double s = std::sin(theta);
    v = (std::sin((1.0 - alpha) * theta) / s) * va + (std::sin(alpha * theta) / s) * vb;
    v.normalize();
  }
  Eigen::Quaterniond q;
  q.coeffs() = v;  // Eigen stores xyzw; v was built from the same storage
  return canonical(q);
}

Eigen::Matrix3d slerp(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b, double alpha) {
  return slerp(Eigen::Quaterniond(a), Eigen::Quaterniond(b), alpha).toRotationMatrix();
}

SE3 interpolate(const SE3& a, const SE3& b, double alpha) {
  return SE3(slerp(a.R, b.R, alpha), (1.0 - alpha) * a.t + alpha * b.t);
}

double min_jerk(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
}

}  // namespace egowam::geo
