#pragma once
// A synthetic Aria recording written in the exact MPS file formats (CSV headers as
// documented, JSONL calibration, PNG frames named by device-time ns) from known poses, for
// the importer tests. Ground truth:
//   T_world_device(t): smooth non-linear motion (sampled at 1 kHz in the trajectory file)
//   T_device_camera:   a fixed transform with a large rotation and an offset
//   hands:             world-frame palm frames moving at constant linear and angular
//                      velocity (so slerp/lerp between samples is exact), tracked at 20 Hz
//                      and written at 60 Hz rows with repeats (stale) in between
#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <vector>

#include "egowam/geometry/se3.h"

namespace egowam::importers::testing {

struct SyntheticAria {
  // Recording layout.
  int64_t t0_us = 1'000'000;      // first trajectory sample (device clock)
  double duration_s = 4.0;        // trajectory span
  double traj_hz = 1000.0;
  double hand_row_hz = 60.0;      // rows in the hand file
  int hand_update_every = 3;      // a new hand value every 3rd row (20 Hz); repeats between
  double fps = 30.0;
  int64_t frame_offset_ns = 333'333;  // frames fall between trajectory samples
  double frames_start_s = 0.1, frames_end_s = 3.9;
  int image_w = 64, image_h = 48;
  bool landmarks = true;          // hand_tracking_results.csv (else wrist_and_palm_poses.csv)
  // Hand gaps (confidence -1), device-clock seconds from t0: [begin, end).
  std::vector<std::pair<double, double>> left_gaps, right_gaps;

  // Ground truth.
  geo::SE3 T_world_device(double t_s) const;
  geo::SE3 T_device_camera() const;
  geo::SE3 T_world_hand(const std::string& side, double t_s) const;  // palm frame, origin palm
  /// The grasp frame (geometry/grasp_frame.h) of the written landmarks: origin 4.2 cm out of the
  /// palm along the (tilted) normal, x = that normal, y = thumb -> fingertips = -y of the palm
  /// frame (right hand; left: +y).
  geo::SE3 T_world_grasp(const std::string& side, double t_s) const;
  double tip_distance(const std::string& side, double t_s) const;
  std::vector<double> fisheye_params() const;  // 15 FisheyeRadTanThinPrism parameters

  /// Frame times (ns) the recording's frames have.
  std::vector<int64_t> frame_times_ns() const;
  /// Seconds since t0 of a device time in ns.
  double seconds(int64_t t_ns) const { return static_cast<double>(t_ns - t0_us * 1000) * 1e-9; }

  /// Writes <dir>/mps/{slam/closed_loop_trajectory.csv, slam/online_calibration.jsonl,
  /// hand_tracking/<hand file>} and <dir>/frames/<t_ns>.png.
  void write(const std::string& dir) const;
};

/// Distances between poses: metres and degrees.
double position_error_m(const geo::SE3& a, const geo::SE3& b);
double rotation_error_deg(const geo::SE3& a, const geo::SE3& b);

/// Reads a text file's lines / writes lines back (for corrupting fixtures).
std::vector<std::string> read_lines(const std::string& path);
void write_lines(const std::string& path, const std::vector<std::string>& lines);

}  // namespace egowam::importers::testing
