// Scripted cup-on-saucer demonstrations: one front grasp (demo::grasp_style) for the robot and
// the human, who moves faster with a moving head (unaligned: twists the cup in transport;
// steady: keeps the head on the task).
#include <Eigen/Geometry>
#include <cmath>

#include "egowam/core/error.h"
#include "demo_common.h"
#include "egowam/sim/demonstrators/demonstrator.h"
#include "egowam/sim/demonstrators/trajectory.h"
#include "egowam/sim/robot.h"
#include "egowam/sim/tasks/cup_on_saucer.h"

namespace egowam::sim {
namespace {

Eigen::Matrix4d pose_at(const Eigen::Matrix3d& R, const Eigen::Vector3d& p) { return make_pose(R, p); }

class CupOnSaucerDemo : public demo::ScriptedDemo {
 public:
  CupOnSaucerDemo(const CupOnSaucerLayout& L, const std::string& embodiment, const std::string& style,
                  std::mt19937_64& rng)
      : ScriptedDemo(embodiment == "robot", L.table_height, rng) {
    auto dt = [&](double seconds) { return duration(seconds, rng); };
    const double table = L.table_height;
    const double saucer_top = L.saucer.z() + L.saucer_half_height;
    const demo::GraspStyle g = demo::grasp_style(embodiment, style, L.cup_radius, L.cup_half_height);
    const Eigen::Matrix3d& R_grasp = g.R;
    const Eigen::Vector3d& approach = g.approach;
    const Eigen::Vector3d& offset = g.offset;
    const double grasp_z = g.z;
    if (robot_) {
      rest_[0] = demo::robot_ready(0);
      rest_[1] = demo::robot_ready(1);
    } else {
      // Palms at the sides; the left hand rests palm-down, out of the way (never used).
      rest_[0] = demo::human_grasp_of_palm(
          0,           pose_at(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix(), Eigen::Vector3d(0.12, 0.32, table + 0.22)));
      rest_[1] = demo::human_palm_holding(1, g, Eigen::Vector3d(0.12, -0.32, table + 0.22));
    }
    const Eigen::Vector3d cup_xy(L.cup.x(), L.cup.y(), table);
    const Eigen::Vector3d saucer_xy(L.saucer.x(), L.saucer.y(), table);
    const Eigen::Vector3d grasp = cup_xy + offset + Eigen::Vector3d(0, 0, grasp_z);
    const Eigen::Vector3d pre = grasp - 0.10 * approach + Eigen::Vector3d(0, 0, 0.02);
    const double lift = 0.10;
    // Holding pose relative to the cup: transport keeps it (optionally twisting about the cup axis).
    const double place_z = saucer_top + grasp_z + 0.006 - table;
    const double twist = demo::transport_twist(g, rng);
    const Eigen::Matrix3d R_twist = Eigen::AngleAxisd(twist, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d place = saucer_xy + R_twist * offset + Eigen::Vector3d(0, 0, place_z);
    const Eigen::Matrix3d R_place = R_twist * R_grasp;
    const Eigen::Vector3d place_approach = R_twist * approach;

    Trajectory& T = arm_[1];
    T.add(0.0, rest_[1], 0);
    T.add(pause_ + dt(0.3), rest_[1], 0);
    T.add(dt(0.7), pose_at(R_grasp, pre + Eigen::Vector3d(0, 0, 0.08)), 0);
    T.add(dt(0.6), pose_at(R_grasp, pre), 0);
    T.add(dt(0.8), pose_at(R_grasp, grasp), 0);
    T.add(dt(0.5), pose_at(R_grasp, grasp), 1);
    const double t_grasped = T.end_s();
    T.add(dt(0.8), pose_at(R_grasp, grasp + Eigen::Vector3d(0, 0, lift)), 1);
    T.add(dt(1.3), pose_at(R_place, place + Eigen::Vector3d(0, 0, lift)), 1);
    const double t_over = T.end_s();
    T.add(dt(0.9), pose_at(R_place, place), 1);
    T.add(dt(0.2), pose_at(R_place, place), 1);
    T.add(dt(0.5), pose_at(R_place, place), 0);
    const double t_released = T.end_s();
    T.add(dt(0.7), pose_at(R_place, place - 0.10 * place_approach), 0);
    T.add(dt(0.7), pose_at(R_place, place - 0.12 * place_approach + Eigen::Vector3d(0, 0, 0.08)), 0);
    arm_[0].add(0.0, rest_[0], 0);
    duration_s_ = T.end_s();

    // The wearer looks at the cup, glances around after lifting, at the saucer, then away
    // (steady: at the cup, then at the saucer; the glances are drawn all the same, so that a
    // seed gives the default episode with only the head changed).
    auto glance = [&] { return Eigen::Vector3d(uniform(rng, 0.25, 0.6), uniform(rng, -0.3, 0.3), table); };
    const Eigen::Vector3d after_lift = glance(), after_release = glance();
    head_.look(0.0, cup_xy);
    head_.look(t_grasped + 0.1, g.steady_head ? cup_xy : after_lift);
    head_.look(0.5 * (t_grasped + t_over) + 0.2, saucer_xy);
    head_.look(t_released + 0.3, g.steady_head ? saucer_xy : after_release);
  }

 private:
  std::array<Eigen::Matrix4d, 2> rest_;
};

}  // namespace

Eigen::Matrix4d robot_head_pose() {
  return look_at(Eigen::Vector3d(-0.08, 0, 1.22), Eigen::Vector3d(0.36, 0, kLabTableZ));
}

std::unique_ptr<Demonstrator> demo::make_cup_on_saucer_demo(const CupOnSaucerLayout& layout, const std::string& embodiment,
                                                           const std::string& style, std::mt19937_64& rng) {
  return std::make_unique<CupOnSaucerDemo>(layout, embodiment, style, rng);
}

}  // namespace egowam::sim
