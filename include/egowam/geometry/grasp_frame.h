#pragma once
// The grasp frame: the one end-effector convention of every embodiment (DESIGN.md "Aligned
// action channel"). Recorded poses `pose/<side>/T_world_ee` are grasp frames.
//
//   origin  the point that closes on the object: robot, midway between the jaw pads; hand,
//           between the thumb tip and the opposing fingertips when they close on a cup-sized
//           object. It is fixed to the gripper or palm: it does not move while the jaws or
//           fingers close (the robot's jaw centre does not move either).
//   x       approach: the direction the gripper or hand moves in to reach the object
//           (robot: along the jaws, out of the wrist; hand: the palm normal, out of the palm).
//   y       closing axis: the line the jaws or thumb and fingers close along. Hands: right
//           hand from the thumb towards the fingertips, left hand from the fingertips towards
//           the thumb (mirror images), so that z points from the little finger towards the
//           index finger on both; robot: its jaw axis (either sign by symmetry).
//   z       x × y (right-handed).
// A right or left hand holding an upright cup from behind (palm forward) thus has x forward,
// z up, like a robot gripper grasping it from behind.
// Metres; the frame of the input points is the frame of the result (device, world, hand).
//
// Hand landmarks (Aria MPS, the simulator's hand): the origin sits kHandGraspDepth_m in front
// of the palm centre along the palm normal (where a ~6 cm object's axis is when the hand
// holds it); x is the palm normal; y is thumb tip -> mean(index tip, middle tip) (right hand;
// the reverse for the left), orthogonalised against x. The thumb-fingertip direction barely turns while the hand closes
// (only its length shrinks), and the origin does not depend on the tips at all.
#include <Eigen/Core>

#include <optional>

#include "egowam/geometry/se3.h"

namespace egowam::geo {

/// Distance of a hand's grasp-frame origin in front of the palm centre, along the palm normal
/// (m): palm half-thickness (~1.1 cm) plus a cup radius (3 cm) plus a 1 mm gap.
inline constexpr double kHandGraspDepth_m = 0.042;

/// The grasp frame T_frame_grasp with origin `closing_point`, x = `approach` (normalised, kept
/// exactly) and y = `closing_axis` orthogonalised against x (Gram-Schmidt), z = x × y.
/// nullopt when `approach` is (near) zero or `closing_axis` is (near) parallel to it
/// (less than 1e-6 of its length left after removing the approach component).
std::optional<SE3> grasp_frame(const Eigen::Vector3d& closing_point, const Eigen::Vector3d& approach,
                               const Eigen::Vector3d& closing_axis);

/// Hand landmarks in one frame (device or world), metres. palm_normal points out of the palm
/// (any length > 0).
struct HandLandmarks {
  Eigen::Vector3d wrist = Eigen::Vector3d::Zero();
  Eigen::Vector3d palm = Eigen::Vector3d::Zero();  // palm centre
  Eigen::Vector3d palm_normal = Eigen::Vector3d::Zero();
  Eigen::Vector3d thumb_tip = Eigen::Vector3d::Zero();
  Eigen::Vector3d index_tip = Eigen::Vector3d::Zero();
  Eigen::Vector3d middle_tip = Eigen::Vector3d::Zero();
};

/// The grasp frame of a hand (conventions above; `left` mirrors the closing axis). When thumb
/// tip -> fingertips is degenerate (tips together, or along the normal) the closing axis falls
/// back to wrist -> palm (the direction the fingers point, which the thumb closes along in a
/// power grasp), mirrored alike. nullopt when the normal is zero or that fallback is
/// degenerate too.
std::optional<SE3> grasp_frame_from_hand(const HandLandmarks& hand, bool left, double depth_m = kHandGraspDepth_m);

/// Normalised closure 0 = open ... 1 = closed from a thumb-tip to fingertip distance d (m):
/// clamp((open_m - d) / (open_m - closed_m), 0, 1). open_m must exceed closed_m.
double closure_from_tip_distance(double d_m, double open_m, double closed_m);

}  // namespace egowam::geo
