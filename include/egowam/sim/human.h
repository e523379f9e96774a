#pragma once
// The human embodiment inside a World: two free hands (palm, three fingers, a thumb) welded
// softly to mocap targets, fingers closed by position actuators, and a moving head camera.
//
// Hand (palm) frame: origin at the palm centre, x along the fingers (the thumb sits at the
// proximal -x edge and opposes them), z out of the palm side (thumb and fingers curl to +z).
// Grasp frame (geometry/grasp_frame.h), what is commanded and recorded: origin
// kHandGraspDepth_m in front of the palm centre (hand z), where a cup's axis sits in the
// closed hand; x = approach = hand z; y = closing axis = hand x (thumb -> fingers) for the
// right hand, -x for the left (mirror images, as for real hands); z = x × y. It is fixed to
// the palm: closing the fingers does not move it (like the robot's jaw centre).
#include <Eigen/Core>

#include <array>

#include "egowam/sim/world.h"

namespace egowam::sim {

/// T_hand_grasp of hand `hand` (0 left, 1 right): the grasp frame in the palm frame, the one
/// place it is defined.
Eigen::Matrix4d T_hand_grasp(int hand);

class Human {
 public:
  /// Binds to the hands of `world` (a human scene). Hand 0 is left, 1 right.
  explicit Human(World& world);

  /// Teleports hand `hand` and its mocap target so its grasp frame is at T_world_grasp, open
  /// fingers (reset only).
  void place_hand(int hand, const Eigen::Matrix4d& T_world_grasp);
  /// Moves the mocap target of `hand` so its grasp frame goes to T_world_grasp, and commands
  /// finger closure in [0, 1] (0 straight fingers, 1 closed around a cup-sized object).
  void command_hand(int hand, const Eigen::Matrix4d& T_world_grasp, double closure);
  /// Where the hand's grasp frame is (from the palm body, not its target).
  Eigen::Matrix4d grasp_pose(int hand) const;
  /// Where the palm is (hand frame), world.
  Eigen::Matrix4d palm_pose(int hand) const;
  /// The last commanded finger closure in [0, 1]: the recorded gripper value.
  double closure_command(int hand) const { return closure_[hand]; }
  /// Sets the head (ego camera) pose, MuJoCo camera convention (see look_at).
  void set_head(const Eigen::Matrix4d& T_world_head);

 private:
  World& world_;
  int head_;
  std::array<int, 2> palm_, target_, free_qadr_, free_dadr_;
  std::array<std::array<int, 8>, 2> finger_act_;
  std::array<double, 2> closure_ = {0, 0};
};

}  // namespace egowam::sim
