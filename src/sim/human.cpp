#include "egowam/sim/human.h"

#include <Eigen/Geometry>
#include <algorithm>

#include "egowam/geometry/grasp_frame.h"

namespace egowam::sim {
namespace {

const char* kSide[2] = {"left", "right"};
constexpr double kClosureMax = 1.55;  // finger joint angle at full closure (rad)
// Closure has the robot gripper's scale: its jaws (9 cm apart open) meet a 6 cm cup at 1/3 of
// their travel, and the fingers meet one at kClosureContact, so closure 1/3 maps to that angle
// (linear on either side). The recorded closure at first contact then means what the robot's does.
constexpr double kClosureAtContact = 1.0 / 3.0;
constexpr double kClosureContact = 1.2;  // finger joint angle where the tips reach a 6 cm cup (rad)

double finger_angle(double closure) {
  if (closure <= kClosureAtContact) return kClosureContact * closure / kClosureAtContact;
  return kClosureContact + (kClosureMax - kClosureContact) * (closure - kClosureAtContact) / (1 - kClosureAtContact);
}

}  // namespace

Eigen::Matrix4d T_hand_grasp(int hand) {
  // Approach = palm normal (hand z); closing axis = thumb -> fingers (hand x), mirrored on the
  // left hand: geometry/grasp_frame.h's hand convention.
  static const std::array<Eigen::Matrix4d, 2> T = [] {
    std::array<Eigen::Matrix4d, 2> out;
    for (int h = 0; h < 2; ++h)
      out[h] = geo::grasp_frame(Eigen::Vector3d(0, 0, geo::kHandGraspDepth_m), Eigen::Vector3d::UnitZ(),
                                (h == 0 ? -1.0 : 1.0) * Eigen::Vector3d::UnitX())->matrix();
    return out;
  }();
  return T[hand];
}

Human::Human(World& world) : world_(world), head_(world.body("head")) {
  const mjModel* m = world.model();
  for (int h = 0; h < 2; ++h) {
    const std::string p = std::string("hand_") + kSide[h];
    palm_[h] = world.body(p);
    target_[h] = world.body(p + "_target");
    const int free = world.joint(p + "_free");
    free_qadr_[h] = m->jnt_qposadr[free];
    free_dadr_[h] = m->jnt_dofadr[free];
    int i = 0;
    for (const char* f : {"f0", "f1", "f2", "thumb"})
      for (const char* seg : {"a", "b"}) finger_act_[h][i++] = world.actuator(p + "_" + f + "_" + seg);
  }
}

void Human::place_hand(int hand, const Eigen::Matrix4d& T_world_grasp) {
  const Eigen::Matrix4d T = T_world_grasp * T_hand_grasp(hand).inverse();
  mjData* d = world_.data();
  Eigen::Quaterniond q(Eigen::Matrix3d(T.block<3, 3>(0, 0)));  // free joint qpos: xyz + quat wxyz
  double* qpos = d->qpos + free_qadr_[hand];
  for (int i = 0; i < 3; ++i) qpos[i] = T(i, 3);
  qpos[3] = q.w(); qpos[4] = q.x(); qpos[5] = q.y(); qpos[6] = q.z();
  for (int i = 0; i < 6; ++i) d->qvel[free_dadr_[hand] + i] = 0;
  command_hand(hand, T_world_grasp, 0.0);
  world_.forward();
}

void Human::command_hand(int hand, const Eigen::Matrix4d& T_world_grasp, double closure) {
  // The mocap target drives the palm: T_world_hand = T_world_grasp * T_grasp_hand.
  world_.set_mocap(target_[hand], T_world_grasp * T_hand_grasp(hand).inverse());
  closure_[hand] = std::clamp(closure, 0.0, 1.0);
  const double angle = finger_angle(closure_[hand]);
  for (int a : finger_act_[hand]) world_.data()->ctrl[a] = angle;
}

Eigen::Matrix4d Human::palm_pose(int hand) const { return world_.body_pose(palm_[hand]); }

Eigen::Matrix4d Human::grasp_pose(int hand) const { return palm_pose(hand) * T_hand_grasp(hand); }

void Human::set_head(const Eigen::Matrix4d& T_world_head) { world_.set_mocap(head_, T_world_head); }

}  // namespace egowam::sim
