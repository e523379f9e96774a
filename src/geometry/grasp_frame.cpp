#include "egowam/geometry/grasp_frame.h"

#include <algorithm>

namespace egowam::geo {

std::optional<SE3> grasp_frame(const Eigen::Vector3d& closing_point, const Eigen::Vector3d& approach,
                               const Eigen::Vector3d& closing_axis) {
  const double a_norm = approach.norm();
  if (!(a_norm > 1e-9)) return std::nullopt;
  const Eigen::Vector3d x = approach / a_norm;
  // Gram-Schmidt: x stays exact, y loses its approach component.
  const Eigen::Vector3d y_raw = closing_axis - x.dot(closing_axis) * x;
  if (!(y_raw.norm() > 1e-6 * closing_axis.norm()) || !(y_raw.norm() > 1e-12)) return std::nullopt;
  const Eigen::Vector3d y = y_raw.normalized();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = x.cross(y);
  return SE3(R, closing_point);
}

std::optional<SE3> grasp_frame_from_hand(const HandLandmarks& h, bool left, double depth_m) {
  const double n_norm = h.palm_normal.norm();
  if (!(n_norm > 1e-9)) return std::nullopt;
  const Eigen::Vector3d n = h.palm_normal / n_norm;
  const Eigen::Vector3d origin = h.palm + depth_m * n;
  // Right hand: thumb -> fingertips; left hand: the mirror image, fingertips -> thumb.
  const double sign = left ? -1.0 : 1.0;
  const Eigen::Vector3d tips = sign * (0.5 * (h.index_tip + h.middle_tip) - h.thumb_tip);
  // Tips together (a closed fist) or lined up along the normal: the fingers' direction.
  const Eigen::Vector3d tips_in_plane = tips - n.dot(tips) * n;
  if (tips_in_plane.norm() > 1e-4) return grasp_frame(origin, n, tips);
  return grasp_frame(origin, n, sign * (h.palm - h.wrist));
}

double closure_from_tip_distance(double d_m, double open_m, double closed_m) {
  const double span = open_m - closed_m;
  if (!(span > 0)) return 0.0;
  return std::clamp((open_m - d_m) / span, 0.0, 1.0);
}

}  // namespace egowam::geo
