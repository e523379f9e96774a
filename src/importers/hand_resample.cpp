#include "egowam/importers/hand_resample.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "egowam/core/error.h"
#include "egowam/geometry/interpolate.h"

namespace egowam::importers {

using namespace io;  // the episode store and dataset folders it writes
using namespace io::import;  // the formats it reads
namespace {

// A usable sample: its row, time, world-frame hand pose and tip distance.
struct Usable {
  size_t row;
  int64_t t_ns;
  geo::SE3 T_world_hand;
  double tip_distance_m;
};

bool is_repeat(const HandObservation& a, const HandObservation& b, double tol) {
  if ((a.wrist_device - b.wrist_device).norm() > tol || (a.palm_device - b.palm_device).norm() > tol) return false;
  if ((a.palm_normal_device - b.palm_normal_device).norm() > tol) return false;
  if (a.landmarks_device.size() != b.landmarks_device.size()) return false;
  for (size_t i = 0; i < a.landmarks_device.size(); ++i)
    if ((a.landmarks_device[i] - b.landmarks_device[i]).norm() > tol) return false;
  if (a.T_device_wrist && b.T_device_wrist) {
    if ((a.T_device_wrist->t - b.T_device_wrist->t).norm() > tol) return false;
    if ((a.T_device_wrist->R - b.T_device_wrist->R).norm() > tol) return false;
  }
  return true;
}

}  // namespace

bool hand_frame_device(const HandObservation& h, const HandTracking& tracking, const std::string& side,
                       const HandOptions& options, geo::SE3& T_device_hand) {
  if (options.frame == "device_wrist") {
    if (!tracking.has_wrist_pose)
      fail(tracking.source, ": line 1 (header): missing column 'tx_", side,
           "_device_wrist' (hand frame 'device_wrist' needs T_device_wrist from hand_tracking_results.csv)");
    T_device_hand = *h.T_device_wrist;
    return true;
  }
  if (options.frame != "grasp" && options.frame != "palm_normal")
    fail("import.aria.hand_frame = '", options.frame, "', expected 'grasp', 'palm_normal' or 'device_wrist'");
  if (!tracking.has_normals)
    fail(tracking.source, ": line 1 (header): missing column 'nx_", side, "_palm_device' (hand frame '",
         options.frame, "' needs palm normals)");
  if (options.frame == "grasp") {
    if (!tracking.has_landmarks)
      fail(tracking.source, ": no hand landmarks (hand frame 'grasp' needs the thumb, index and middle fingertips "
           "of hand_tracking_results.csv; import.aria.hand_frame=palm_normal imports this file in the old palm "
           "frame, which is not the robot's grasp frame)");
    if (!(options.grasp_depth_m >= 0))
      fail("import.aria.grasp_depth_m = ", options.grasp_depth_m, ", expected >= 0");
    if (h.landmarks_device.size() <= static_cast<size_t>(kLandmarkMiddleTip)) return false;
    geo::HandLandmarks lm;
    lm.wrist = h.wrist_device;
    lm.palm = h.palm_device;
    lm.palm_normal = h.palm_normal_device;
    lm.thumb_tip = h.landmarks_device[kLandmarkThumbTip];
    lm.index_tip = h.landmarks_device[kLandmarkIndexTip];
    lm.middle_tip = h.landmarks_device[kLandmarkMiddleTip];
    const std::optional<geo::SE3> T = geo::grasp_frame_from_hand(lm, side == "left", options.grasp_depth_m);
    if (!T) return false;
    T_device_hand = *T;
    return true;
  }
  const Eigen::Vector3d wp = h.wrist_device - h.palm_device;
  const double n_norm = h.palm_normal_device.norm();
  if (wp.norm() < 1e-6 || n_norm < 1e-9) return false;
  const Eigen::Vector3d x = wp.normalized();
  const Eigen::Vector3d z0 = h.palm_normal_device / n_norm;
  const Eigen::Vector3d y_raw = z0.cross(x);
  if (y_raw.norm() < 1e-6) return false;  // normal parallel to wrist - palm
  const Eigen::Vector3d y = y_raw.normalized();
  const Eigen::Vector3d z = x.cross(y);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  if (options.origin != "palm" && options.origin != "wrist")
    fail("import.aria.hand_origin = '", options.origin, "', expected 'palm' or 'wrist'");
  T_device_hand = geo::SE3(R, options.origin == "palm" ? h.palm_device : h.wrist_device);
  return true;
}

float grip_from_distance(double d_m, const HandOptions& options) {
  return static_cast<float>(geo::closure_from_tip_distance(d_m, options.grip_open_m, options.grip_closed_m));
}

HandAtFrames resample_hand(const HandTracking& tracking, const std::string& side, const PoseTrack& T_world_device,
                           const std::vector<int64_t>& frame_t_ns, const HandOptions& options,
                           int64_t trajectory_max_gap_ns) {
  if (!(options.max_gap_s >= 0)) fail("import.aria.max_hand_gap_s = ", options.max_gap_s, ", expected >= 0");
  if (!(options.grip_open_m > options.grip_closed_m))
    fail("import.aria.grip_open_m = ", options.grip_open_m, " must exceed grip_closed_m = ", options.grip_closed_m);
  const auto& hand = tracking.hand(side);
  HandAtFrames out;
  out.counts.samples = static_cast<int64_t>(hand.size());
  out.has_grip = tracking.has_landmarks;

  // Usable samples in the world frame.
  std::vector<Usable> usable;
  std::vector<int64_t> missing_before(hand.size() + 1, 0);  // missing rows in [0, i)
  const HandObservation* last = nullptr;
  for (size_t i = 0; i < hand.size(); ++i) {
    const HandObservation& h = hand[i];
    missing_before[i + 1] = missing_before[i] + 1;  // undone below when the row is usable or stale
    if (!h.valid()) {
      ++out.counts.missing;
      continue;
    }
    if (last && is_repeat(h, *last, options.stale_tolerance_m)) {
      ++out.counts.stale;
      missing_before[i + 1] = missing_before[i];  // stale rows are normal between updates
      continue;
    }
    geo::SE3 T_device_hand;
    const auto T_world_dev = T_world_device.at(tracking.t_ns[i], trajectory_max_gap_ns);
    if (!hand_frame_device(h, tracking, side, options, T_device_hand) || !T_world_dev) {
      ++out.counts.missing;
      continue;
    }
    last = &h;
    missing_before[i + 1] = missing_before[i];
    // Thumb tip to the fingertips the closing axis points at (geometry/grasp_frame.h).
    double d = 0;
    if (h.landmarks_device.size() > static_cast<size_t>(kLandmarkMiddleTip)) {
      const Eigen::Vector3d tips =
          0.5 * (h.landmarks_device[kLandmarkIndexTip] + h.landmarks_device[kLandmarkMiddleTip]);
      d = (h.landmarks_device[kLandmarkThumbTip] - tips).norm();
    }
    usable.push_back({i, tracking.t_ns[i], *T_world_dev * T_device_hand, d});
  }

  // Interpolate to the frame times.
  const int64_t max_gap_ns = static_cast<int64_t>(std::llround(options.max_gap_s * 1e9));
  std::vector<int64_t> t_usable(usable.size());
  for (size_t j = 0; j < usable.size(); ++j) t_usable[j] = usable[j].t_ns;
  const size_t F = frame_t_ns.size();
  out.T_world_hand.assign(F, geo::SE3());
  out.valid.assign(F, 0);
  out.grip.assign(F, 0.f);
  for (size_t f = 0; f < F; ++f) {
    const int64_t t = frame_t_ns[f];
    const int64_t j = last_at_or_before(t_usable, t);
    if (j >= 0 && t_usable[j] == t) {
      out.T_world_hand[f] = usable[j].T_world_hand;
      out.grip[f] = out.has_grip ? grip_from_distance(usable[j].tip_distance_m, options) : 0.f;
      out.valid[f] = 1;
      ++out.counts.frames_exact;
      continue;
    }
    if (j < 0 || j + 1 >= static_cast<int64_t>(usable.size()) || t_usable[j + 1] - t_usable[j] > max_gap_ns) {
      ++out.counts.frames_masked;
      continue;
    }
    const Usable& a = usable[j];
    const Usable& b = usable[j + 1];
    const double alpha = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    out.T_world_hand[f] = geo::interpolate(a.T_world_hand, b.T_world_hand, alpha);
    const double d = (1 - alpha) * a.tip_distance_m + alpha * b.tip_distance_m;
    out.grip[f] = out.has_grip ? grip_from_distance(d, options) : 0.f;
    out.valid[f] = 1;
    // Across missing samples (not just stale repeats): a filled gap.
    if (missing_before[b.row] - missing_before[a.row + 1] > 0) ++out.counts.frames_gap_filled;
    else ++out.counts.frames_interpolated;
  }
  return out;
}

}  // namespace egowam::importers
