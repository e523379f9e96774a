#include "demo_common.h"

#include <cmath>

#include "egowam/core/error.h"
#include "egowam/geometry/interpolate.h"
#include "egowam/sim/demonstrators/trajectory.h"
#include "egowam/sim/human.h"
#include "egowam/sim/scene.h"

namespace egowam::sim::demo {

Eigen::Matrix4d robot_ready(int arm) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T(0, 3) = 0.22;
  T(1, 3) = arm == 0 ? kArmBaseY : -kArmBaseY;
  T(2, 3) = kArmBaseZ + 0.25;
  return T;
}

HeadMotion::HeadMotion(const Eigen::Vector3d& eye, std::mt19937_64& rng) : eye_(eye) {
  for (int i = 0; i < 9; ++i) {
    freq_[i] = uniform(rng, 0.15, 0.6);
    phase_[i] = uniform(rng, 0, 2 * M_PI);
  }
}

Eigen::Matrix4d HeadMotion::pose(double t) const {
  auto wave = [&](int i) { return std::sin(2 * M_PI * freq_[i] * t + phase_[i]); };
  const Eigen::Vector3d sway(0.015 * wave(0), 0.02 * wave(1), 0.012 * wave(2));
  const Eigen::Vector3d jitter(0.02 * wave(3), 0.025 * wave(4), 0.01 * wave(5));
  Eigen::Vector3d target = looks_.front().second;
  for (size_t i = 1; i < looks_.size(); ++i) {
    if (t < looks_[i].first - kTurn_s) break;
    const double s = geo::min_jerk((t - (looks_[i].first - kTurn_s)) / kTurn_s);
    target = (1 - s) * looks_[i - 1].second + s * looks_[i].second;
    if (s < 1) break;
  }
  return look_at(eye_ + sway, target + jitter, 0.05 * wave(6));
}

ScriptedDemo::ScriptedDemo(bool robot, double table_height, std::mt19937_64& rng)
    : robot_(robot),
      head_(Eigen::Vector3d(-0.16 + uniform(rng, -0.03, 0.03), uniform(rng, -0.05, 0.05), table_height + 0.55), rng),
      pause_(uniform(rng, 0.0, 0.3)) {}

Command ScriptedDemo::command(double t) const {
  Command c;
  for (int a = 0; a < 2; ++a) arm_[a].sample(t, c.T_world_target[a], c.grip[a]);
  c.T_world_head = robot_ ? robot_head_pose() : head_.pose(t);
  return c;
}

std::array<bool, 2> ScriptedDemo::uses() const {
  std::array<bool, 2> used = {false, false};
  for (int a = 0; a < 2; ++a)
    for (const Keyframe& k : arm_[a].keys())
      if (!k.pose.isApprox(arm_[a].keys().front().pose, 1e-12) || k.grip != arm_[a].keys().front().grip) used[a] = true;
  return used;
}

GraspStyle grasp_style(const std::string& embodiment, const std::string& style, double radius, double half_height) {
  if (embodiment == "robot")
    check(style == "default", "sim: unknown demonstrator style '", style, "' for robot (known: default)");
  else
    check(style == "default" || style == "unaligned" || style == "steady", "sim: unknown demonstrator style '",
          style, "' for human (known: default, unaligned, steady)");
  // One grasp for every embodiment and style (the grasp frame is the commanded frame): from
  // the front, jaws or thumb and fingers closing along world y, origin on the object's axis.
  GraspStyle g;
  g.R.setIdentity();
  g.approach = Eigen::Vector3d::UnitX();
  g.offset.setZero();
  g.z = std::max(0.03, 0.8 * half_height);
  g.twists = style == "unaligned";
  g.steady_head = style == "steady";
  return g;
}

GraspStyle human_side_grasp(const std::string& style, double radius, double half_height) {
  check(style == "default" || style == "unaligned" || style == "steady", "sim: unknown demonstrator style '", style,
        "' for human (known: default, unaligned, steady)");
  // The palm (right hand) faces +y against the object, fingers along +x (unaligned: -x).
  const double sign = style == "default" ? 1.0 : -1.0;
  Eigen::Matrix3d R_world_hand;
  R_world_hand.col(0) = sign * Eigen::Vector3d::UnitX();
  R_world_hand.col(1) = -sign * Eigen::Vector3d::UnitZ();
  R_world_hand.col(2) = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d p_object_hand = -(radius + 0.013) * Eigen::Vector3d::UnitY();
  const Eigen::Matrix4d T_world_grasp = make_pose(R_world_hand, p_object_hand) * T_hand_grasp(1);
  GraspStyle g;
  g.R = T_world_grasp.block<3, 3>(0, 0);
  g.approach = Eigen::Vector3d::UnitY();
  g.offset = T_world_grasp.block<3, 1>(0, 3);
  g.z = std::max(0.047, half_height);
  g.twists = style == "unaligned";
  g.steady_head = style == "steady";
  return g;
}

Eigen::Matrix4d human_grasp_of_palm(int hand, const Eigen::Matrix4d& T_world_hand) {
  return T_world_hand * T_hand_grasp(hand);
}

Eigen::Matrix4d human_palm_holding(int hand, const GraspStyle& g, const Eigen::Vector3d& p_world_palm) {
  const Eigen::Matrix3d R_world_hand = g.R * T_hand_grasp(hand).block<3, 3>(0, 0).transpose();
  return human_grasp_of_palm(hand, make_pose(R_world_hand, p_world_palm));
}

}  // namespace egowam::sim::demo

namespace egowam::sim {

std::unique_ptr<Demonstrator> make_demonstrator(const Task& task, const std::string& embodiment,
                                                const std::string& style, std::mt19937_64& rng) {
  check(embodiment == "robot" || embodiment == "human", "sim: embodiment must be robot or human, got '",
        embodiment, "'");
  return task.demonstrator(embodiment, style, rng);
}

}  // namespace egowam::sim

namespace egowam::sim::demo {

double transport_twist(const GraspStyle& g, std::mt19937_64& rng, double lo, double hi) {
  return g.twists ? M_PI * uniform(rng, lo, hi) : 0.0;
}

}  // namespace egowam::sim::demo
