#pragma once
// Hand poses and grip at camera-frame times from MPS hand tracking.
//
// Each usable hand sample (confidence >= 0, not a repeat of the previous one) is turned into
// a hand frame in the device frame at its own timestamp, moved to the world frame with
// T_world_device at that timestamp, and the world-frame poses are interpolated (slerp) to the
// frame times. Hand tracking updates slower than video (15-20 Hz) and repeats its last value
// in between: such stale samples are dropped, not used as if new. A frame whose bracketing
// usable samples are at most `max_gap_s` apart is interpolated; beyond that (or outside the
// tracked span) it is masked (valid = 0).
//
// Hand frame "grasp" (the default): the grasp frame of geometry/grasp_frame.h, the end-effector
// convention of every embodiment (the simulator's robot and hand record the same frame):
// origin kHandGraspDepth_m (4.2 cm, `grasp_depth_m`) in front of the palm centre along the palm
// normal, where a cup's axis sits in the closed hand (fixed to the palm, so it does not move
// while the fingers close); x = approach = palm normal; y = closing axis = thumb tip ->
// mean(index tip, middle tip) on the right hand, the reverse on the left (so z points towards
// the index finger on both), orthogonalised against x (wrist -> palm when the tips coincide);
// z = x × y. Needs landmarks and palm normals (hand_tracking_results.csv): with
// wrist_and_palm_poses.csv the import fails, naming the file (hand_frame "palm_normal" imports
// such files in the old, unaligned convention).
// Hand frame "palm_normal" (the predecessor convention): x = wrist - palm (normalised),
// z = palm normal, y = z x x, then z = x x y (re-orthonormalised, x kept exactly); origin at
// the palm centre (or the wrist). Hand frame "device_wrist": T_device_wrist from
// hand_tracking_results.csv as is.
//
// Grip: the normalised closure, 0 open ... 1 closed, the quantity every embodiment records
// (the simulator records its closure command). From the distance d between the thumb tip and
// the mean of the index and middle tips when landmarks exist:
// grip = clamp((open_m - d) / (open_m - closed_m), 0, 1); d is interpolated, then mapped.
// Without landmarks the grip is 0.
#include <cstdint>
#include <string>
#include <vector>

#include "egowam/geometry/grasp_frame.h"
#include "egowam/geometry/se3.h"
#include "egowam/io/import/aria_mps.h"
#include "egowam/io/import/pose_track.h"

namespace egowam::importers {

// The Aria MPS formats it reads (io/import/aria_mps.h, pose_track.h).
using io::import::HandObservation;
using io::import::HandTracking;
using io::import::PoseTrack;

struct HandOptions {
  /// "grasp" (needs landmarks and palm normals), "palm_normal" or "device_wrist" (needs
  /// hand_tracking_results.csv with T_device_wrist).
  std::string frame = "grasp";
  /// Grasp frame: its origin's distance in front of the palm centre along the normal (m).
  double grasp_depth_m = geo::kHandGraspDepth_m;
  /// Origin of the palm_normal frame: "palm" or "wrist".
  std::string origin = "palm";
  /// Largest time between usable samples that is interpolated across (s); longer: masked.
  double max_gap_s = 0.25;
  /// A sample whose points all lie within this of the previous usable sample's is stale (m).
  double stale_tolerance_m = 1e-7;
  /// Thumb tip to mean(index, middle tip) distances mapped to grip 1 (closed) and 0 (open), metres.
  double grip_closed_m = 0.02;
  double grip_open_m = 0.08;
};

/// Counts for the import summary.
struct HandCounts {
  int64_t samples = 0;                  // rows in the hand-tracking file
  int64_t missing = 0;                  // confidence < 0 (or degenerate geometry)
  int64_t stale = 0;                    // repeats of the previous sample
  int64_t frames_exact = 0;             // frames at a usable sample's time
  int64_t frames_interpolated = 0;      // frames between usable samples with only stale rows between
  int64_t frames_gap_filled = 0;        // frames interpolated across missing samples
  int64_t frames_masked = 0;            // frames beyond max_gap_s or outside the tracked span
};

/// One hand at the frame times.
struct HandAtFrames {
  std::vector<geo::SE3> T_world_hand;  // [F]; identity where masked
  std::vector<uint8_t> valid;          // [F] 1 = pose known, 0 = masked
  std::vector<float> grip;             // [F] in [0, 1]; 0 without landmarks
  bool has_grip = false;               // grip came from landmarks
  HandCounts counts;
};

/// The hand frame T_device_hand of one observation, or false when its geometry is degenerate
/// (wrist == palm, zero normal, normal parallel to wrist - palm or to the closing axis). Throws when `options`
/// asks for what the file lacks (naming the file and the missing column).
bool hand_frame_device(const HandObservation& h, const HandTracking& tracking, const std::string& side,
                       const HandOptions& options, geo::SE3& T_device_hand);

/// Grip from a thumb tip to fingertips distance (metres).
float grip_from_distance(double d_m, const HandOptions& options);

/// Resamples one hand ("left" or "right") to `frame_t_ns` in the world frame.
/// `trajectory_max_gap_ns`: largest hole in T_world_device that is interpolated across.
HandAtFrames resample_hand(const HandTracking& tracking, const std::string& side, const PoseTrack& T_world_device,
                           const std::vector<int64_t>& frame_t_ns, const HandOptions& options,
                           int64_t trajectory_max_gap_ns);

}  // namespace egowam::importers
