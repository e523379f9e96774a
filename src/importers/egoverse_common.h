#pragma once
// What import-egoverse and export-egoverse share (src/importers/egoverse_import.cpp defines it):
// the pose layout, the hand keypoint convention (both directions, so that an exported hand
// imports to the same grasp frame), the named intrinsics and the extrinsics files.
#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "egowam/geometry/grasp_frame.h"
#include "egowam/geometry/se3.h"
#include "egowam/importers/egoverse.h"

namespace egowam::importers::egoverse {

inline constexpr int kKeypoints = 21;  // MANO21 slots, xyz each
/// EgoVerse marks a failed keypoint estimate with 1e9; anything this large is not a position.
inline constexpr double kMarkerThreshold = 1e8;
inline constexpr double kFailedMarker = 1e9;
inline constexpr int64_t kPadMultiple = 100;  // EgoVerse pads the time axis to a multiple of this

/// EgoVerse's Aria RGB intrinsics (egomimic/utils/egomimicUtils.py ARIA_INTRINSICS): the
/// undistorted, upright pinhole camera at 640 x 480.
inline constexpr double kAriaFocal = 266.50860444, kAriaCx = 320, kAriaCy = 240;
inline constexpr int kAriaWidth = 640, kAriaHeight = 480;

/// Pinhole intrinsics for an image size.
struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;
  /// Scaled to another image size (fx, cx by the width ratio; fy, cy by the height ratio).
  Intrinsics scaled(int to_width, int to_height) const;
  Eigen::Matrix3d K() const;
};

/// `[x, y, z, qw, qx, qy, qz]` -> pose; throws naming `where` for a non-finite value or a
/// quaternion far from unit length (it is normalised otherwise).
geo::SE3 pose_from7(const double* v, const std::string& where);
void pose_to7(const geo::SE3& pose, double* out);

/// T_base_cam of each arm from "identity" or a JSON/YAML file with keys T_base_cam_left and
/// T_base_cam_right (4 x 4, row-major: the camera's pose in that arm's base frame).
std::array<geo::SE3, 2> load_extrinsics(const std::string& spec);

/// Intrinsics of `camera` ("front_1") from "aria" or a JSON/YAML file ({fx, fy, cx, cy,
/// width, height}, for front_1, or such maps keyed by camera); nullopt when a file has none
/// for that camera.
std::optional<Intrinsics> load_intrinsics(const std::string& spec, const std::string& camera);

/// The hand landmarks of one frame of `{side}.obs_keypoints` (63 values): nullopt when a value
/// is not finite or is a failed-estimate marker.
std::optional<geo::HandLandmarks> landmarks_from_keypoints(const double* kp, bool left);
/// Thumb tip to mean(index tip, middle tip) distance of the keypoints.
double tip_distance(const double* kp);

/// 63 keypoints of a schematic hand whose landmarks give back `grasp` (geo::grasp_frame_from_hand
/// with `hands.grasp_depth_m`) and whose tip distance gives back `closure`.
std::array<double, 63> keypoints_for_grasp(const geo::SE3& grasp, double closure, bool left,
                                           const EgoverseHandOptions& hands);
/// The palm centre pose of a grasp frame (the frame moved back along x by the grasp depth).
geo::SE3 palm_from_grasp(const geo::SE3& grasp, const EgoverseHandOptions& hands);

/// "human" for aria_* / mecka_*, "robot" for eva_*; throws naming `where` otherwise.
std::string platform_of(const std::string& embodiment, const std::string& where);

}  // namespace egowam::importers::egoverse
