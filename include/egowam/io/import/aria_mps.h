#pragma once
// Readers of Project Aria MPS (machine perception services) outputs, field names as in
// ../shared/reference/formats.md:
//   closed_loop_trajectory.csv   T_world_device per tracking_timestamp_us (quaternion xyzw)
//   wrist_and_palm_poses.csv     wrist and palm points + palm normals, device frame
//   hand_tracking_results.csv    21 landmarks per hand, T_device_wrist (xyzw), normals
//   online_calibration.jsonl     per-line camera calibrations with T_Device_Camera (wxyz)
// Timestamps are converted from the device clock in microseconds to nanoseconds (the unit
// VRS tools use for frame times). Every reader validates: missing columns, non-numeric
// fields, non-monotonic timestamps and non-unit quaternions each stop with one line naming
// the file, line and column.
#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "egowam/geometry/se3.h"
#include "egowam/io/import/pose_track.h"

namespace egowam::io::import {

/// Reads closed_loop_trajectory.csv (or open_loop_trajectory.csv with `suffix` "odometry"):
/// T_world_device at each tracking_timestamp_us, returned with times in ns.
PoseTrack read_mps_trajectory(const std::string& path, const std::string& suffix = "world");

/// Number of hand-tracking landmarks per hand in hand_tracking_results.csv.
inline constexpr int kNumHandLandmarks = 21;
/// Landmark indices of hand_tracking_results.csv.
inline constexpr int kLandmarkThumbTip = 0;
inline constexpr int kLandmarkIndexTip = 1;
inline constexpr int kLandmarkMiddleTip = 2;
inline constexpr int kLandmarkWrist = 5;
inline constexpr int kLandmarkPalmCentre = 20;

/// One hand at one timestamp, in the device frame at that timestamp (metres).
struct HandObservation {
  double confidence = -1;  // < 0: hand missing (nothing else is read)
  Eigen::Vector3d wrist_device = Eigen::Vector3d::Zero();
  Eigen::Vector3d palm_device = Eigen::Vector3d::Zero();
  Eigen::Vector3d palm_normal_device = Eigen::Vector3d::Zero();  // zero when the file has none
  std::optional<geo::SE3> T_device_wrist;                        // hand_tracking_results only
  std::vector<Eigen::Vector3d> landmarks_device;                 // [21] or empty
  int64_t line = 0;                                              // source line, for messages

  bool valid() const { return confidence >= 0; }
};

/// Hand tracking of both hands, one row per timestamp.
struct HandTracking {
  std::string source;
  std::vector<int64_t> t_ns;             // [N], strictly increasing
  std::vector<HandObservation> left;     // [N]
  std::vector<HandObservation> right;    // [N]
  bool has_normals = false;              // palm normals present
  bool has_landmarks = false;            // 21 landmarks per hand present
  bool has_wrist_pose = false;           // T_device_wrist present

  const std::vector<HandObservation>& hand(const std::string& side) const { return side == "left" ? left : right; }
};

/// Reads wrist_and_palm_poses.csv (palm normals `n{x,y,z}_<side>_palm_device` required).
HandTracking read_wrist_and_palm_poses(const std::string& path);
/// Reads hand_tracking_results.csv: landmarks required (wrist = landmark 5, palm = 20);
/// T_device_wrist (`t{x,y,z}_<side>_device_wrist`, `q{x,y,z,w}_<side>_device_wrist`) and
/// palm normals read when their columns exist.
HandTracking read_hand_tracking_results(const std::string& path);
/// Reads whichever of hand_tracking_results.csv (preferred) and wrist_and_palm_poses.csv
/// exists in `mps_dir` (searched also under hand_tracking/); throws when neither does.
HandTracking read_mps_hands(const std::string& mps_dir);

/// One camera's calibration from one line of online_calibration.jsonl.
struct CameraCalibration {
  int64_t t_ns = 0;
  std::string label;            // "camera-rgb", ...
  std::string model;            // Projection.Name, e.g. "FisheyeRadTanThinPrism"
  std::vector<double> params;   // Projection.Params
  geo::SE3 T_device_camera;     // from T_Device_Camera (UnitQuaternion is [w, [x, y, z]])
  int64_t line = 0;
};

/// Every line's calibration of the camera `label` (lines without it are skipped; none at
/// all is an error), times strictly increasing.
struct CalibrationSeries {
  std::string source;
  std::vector<CameraCalibration> entries;
  /// The entry nearest in time to `t_ns`.
  const CameraCalibration& nearest(int64_t t_ns) const;
};
CalibrationSeries read_online_calibration(const std::string& path, const std::string& label = "camera-rgb");

/// The first of `candidates` that exists in `dir` (also looked for under `subdirs`), or "".
std::string find_mps_file(const std::string& dir, const std::vector<std::string>& candidates,
                          const std::vector<std::string>& subdirs);

}  // namespace egowam::io::import
