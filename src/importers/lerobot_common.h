#pragma once
// What import-lerobot and export-lerobot share (internal): the layout constants of egowam's own
// LeRobot features and the pose packing.
#include <cstdint>
#include <string>

#include "egowam/geometry/se3.h"

namespace egowam::importers::lerobot {

inline constexpr int kArmDims = 8;         // x y z qx qy qz qw gripper
inline constexpr int kStateDims = 2 * kArmDims;
inline constexpr const char* kCameraFeature = "observation.images.";
inline constexpr int64_t kChunksSize = 1000;  // episodes per chunk folder

/// x y z qx qy qz qw of a pose.
void pose_to_xyzw(const geo::SE3& pose, float* out);
/// The pose of x y z + a quaternion in `order` ("xyzw" or "wxyz"); errors name `where`.
geo::SE3 pose_from_quat(const double* v, const std::string& order, const std::string& where);
/// x y z roll pitch yaw (extrinsic X, then Y, then Z) -> pose.
geo::SE3 pose_from_rpy(const double* v, const std::string& where);

}  // namespace egowam::importers::lerobot
