// Scripted bag-grocery demonstrations. The left arm or hand slides the lid open by pushing
// its knob (robot: closed jaws; human: fingertips of a flat hand) while the right one picks the
// three items, most negative y first, and drops each into its slot in the bin. The robot
// grasps from the front (demo::grasp_style) and fills the bin far to near (its wrist trails
// the jaws and must not pass over a loaded item); the human grasps sideways
// (demo::human_side_grasp: its open hand from the front sweeps into the neighbouring items)
// and fills near to far (its fingers wrap the front of the item); humans move ~1.5x faster.
#include <Eigen/Geometry>
#include <cmath>

#include "demo_common.h"
#include "egowam/sim/demonstrators/trajectory.h"

namespace egowam::sim {
namespace {

class BagGroceryDemo : public demo::ScriptedDemo {
 public:
  BagGroceryDemo(const BagGroceryLayout& L, const std::string& embodiment, const std::string& style,
                 std::mt19937_64& rng)
      : ScriptedDemo(embodiment == "robot", L.table_height, rng) {
    auto dt = [&](double seconds) { return duration(seconds, rng); };
    const double table = L.table_height;
    const Eigen::Vector3d up = Eigen::Vector3d::UnitZ(), forward = Eigen::Vector3d::UnitX();
    // Rest poses: the robot's ready pose; a human's hands beside the table.
    std::array<Eigen::Matrix4d, 2> rest;
    const Eigen::Matrix3d palm_down = Eigen::AngleAxisd(M_PI, forward).toRotationMatrix();  // fingers +x, palm -z
    if (robot_) {
      rest = {demo::robot_ready(0), demo::robot_ready(1)};
    } else {
      rest[0] = demo::human_grasp_of_palm(0, make_pose(palm_down, Eigen::Vector3d(0.12, 0.32, table + 0.22)));
      rest[1] = demo::human_palm_holding(1, demo::human_side_grasp(style, 0.02, 0.04), Eigen::Vector3d(0.12, -0.32, table + 0.22));
    }

    // Left: push the knob forward by the lid's travel, lift off, go back to rest.
    {
      const Eigen::Matrix3d R = robot_ ? Eigen::Matrix3d::Identity() : palm_down;
      const double reach = robot_ ? 0.025 : 0.107;  // jaw tips / fingertips ahead of the target frame
      const double grip = robot_ ? 1.0 : 0.0;       // closed jaws push; a flat hand pushes
      const Eigen::Vector3d start = L.knob_face() - (reach + 0.012) * forward;
      const Eigen::Vector3d end = start + (L.lid_travel + 0.012) * forward;
      // The robot's target is its grasp frame; a human's flat hand is placed by its palm.
      auto push = [&](const Eigen::Vector3d& p) {
        return robot_ ? make_pose(R, p) : demo::human_grasp_of_palm(0, make_pose(R, p));
      };
      Trajectory& T = arm_[0];
      T.add(0.0, rest[0], 0);
      T.add(pause_ + dt(0.3), rest[0], grip);
      T.add(dt(0.7), push(start + 0.06 * up), grip);
      T.add(dt(0.5), push(start), grip);
      T.add(dt(1.2), push(end), grip);
      T.add(dt(0.4), push(end + 0.06 * up), grip);
      // Out sideways (+y) first: the right hand is bringing the first item to the bin.
      T.add(dt(0.4), push(end + 0.06 * up + 0.15 * Eigen::Vector3d::UnitY()), grip);
      T.add(dt(0.6), rest[0], 0);
    }

    // Right: three picks and drops.
    const auto slots = L.slots();
    const double lift = 0.12;  // item bottom above the table in transport
    const double drop = 0.06;  // item bottom above the bin floor when released
    Trajectory& T = arm_[1];
    T.add(0.0, rest[1], 0);
    T.add(pause_ + dt(0.3), rest[1], 0);
    head_.look(0.0, L.items[2].pos);
    for (int k = 0; k < 3; ++k) {
      const GroceryItem& item = L.items[2 - k];
      const Eigen::Vector3d slot = slots[robot_ ? 2 - k : k];
      const demo::GraspStyle g = robot_ ? demo::grasp_style(embodiment, style, item.radius, item.half_height)
                                        : demo::human_side_grasp(style, item.radius, item.half_height);
      const Eigen::Vector3d base(item.pos.x(), item.pos.y(), table);
      const Eigen::Vector3d grasp = base + g.offset + g.z * up;
      const Eigen::Vector3d pre = grasp - 0.10 * g.approach + 0.02 * up;
      T.add(dt(0.6), make_pose(g.R, pre + 0.08 * up), 0);
      head_.look(T.end_s(), item.pos);
      T.add(dt(0.4), make_pose(g.R, pre), 0);
      T.add(dt(0.6), make_pose(g.R, grasp), 0);
      T.add(dt(0.4), make_pose(g.R, grasp), 1);
      T.add(dt(0.5), make_pose(g.R, grasp + lift * up), 1);
      const Eigen::Matrix3d twist =
          // Less twist than with the cup: past ~0.7 turns the thumb sweeps into the loaded neighbour.
          Eigen::AngleAxisd(demo::transport_twist(g, rng, 0.45, 0.65), up).toRotationMatrix();
      const Eigen::Matrix3d R_place = twist * g.R;
      const Eigen::Vector3d place = Eigen::Vector3d(slot.x(), slot.y(), table) + twist * g.offset + (drop + g.z) * up;
      head_.look(T.end_s() + 0.2, L.bin);
      T.add(dt(1.0), make_pose(R_place, place + (lift - drop) * up), 1);
      T.add(dt(0.5), make_pose(R_place, place), 1);
      T.add(dt(0.3), make_pose(R_place, place), 0);
      T.add(dt(0.4), make_pose(R_place, place - 0.04 * (twist * g.approach) + 0.08 * up), 0);
    }
    T.add(dt(0.8), rest[1], 0);
    const Eigen::Vector3d away(uniform(rng, 0.25, 0.6), uniform(rng, -0.3, 0.3), table);
    head_.look(T.end_s(), style == "steady" ? L.bin : away);  // steady: no glance away
    duration_s_ = std::max(arm_[0].end_s(), T.end_s());
  }
};

}  // namespace

std::unique_ptr<Demonstrator> demo::make_bag_grocery_demo(const BagGroceryLayout& layout, const std::string& embodiment,
                                                         const std::string& style, std::mt19937_64& rng) {
  return std::make_unique<BagGroceryDemo>(layout, embodiment, style, rng);
}

}  // namespace egowam::sim
