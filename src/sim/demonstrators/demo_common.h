#pragma once
// Pieces the scripted demonstrators share: the robot's ready pose, a wearer's head motion,
// and how each embodiment and style grasps an upright object (cup, can, box).
#include <Eigen/Geometry>

#include <array>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "egowam/sim/demonstrators/demonstrator.h"
#include "egowam/sim/demonstrators/trajectory.h"
#include "egowam/sim/scene.h"
#include "egowam/sim/tasks/bag_grocery.h"
#include "egowam/sim/tasks/cup_on_saucer.h"
#include "egowam/sim/world.h"

namespace egowam::sim::demo {

// The demonstrators of each task (make_demonstrator dispatches on the task).
std::unique_ptr<Demonstrator> make_cup_on_saucer_demo(const CupOnSaucerLayout& layout, const std::string& embodiment,
                                                      const std::string& style, std::mt19937_64& rng);
std::unique_ptr<Demonstrator> make_bag_grocery_demo(const BagGroceryLayout& layout, const std::string& embodiment,
                                                    const std::string& style, std::mt19937_64& rng);

/// Ready pose of a robot arm: gripper pointing forward (+x), above the table edge.
Eigen::Matrix4d robot_ready(int arm);

/// Smooth head motion of a wearer: a base viewpoint with slow sinusoidal sway, looking at a
/// target that moves between the sub-tasks' points of interest (look()) with glances around.
class HeadMotion {
 public:
  HeadMotion(const Eigen::Vector3d& eye, std::mt19937_64& rng);
  void look(double t_s, const Eigen::Vector3d& target) { looks_.push_back({t_s, target}); }
  Eigen::Matrix4d pose(double t) const;

 private:
  static constexpr double kTurn_s = 0.45;
  Eigen::Vector3d eye_;
  double freq_[9], phase_[9];
  std::vector<std::pair<double, Eigen::Vector3d>> looks_;
};

/// A demonstrator scripted as two keyframed trajectories (0 left, 1 right) plus, for a human,
/// a moving head; the robot's head is its fixed mount.
class ScriptedDemo : public Demonstrator {
 public:
  /// Draws the wearer's base viewpoint over a table at `table_height` (robot: drawn, unused)
  /// and the start pause.
  ScriptedDemo(bool robot, double table_height, std::mt19937_64& rng);
  Command command(double t) const override;
  double duration_s() const override { return duration_s_; }
  /// An arm is used when its trajectory changes pose or grip.
  std::array<bool, 2> uses() const override;

 protected:
  /// A segment of nominal robot length `seconds`: humans move 1.5x faster, with +-15 % timing noise.
  double duration(double seconds, std::mt19937_64& rng) const {
    return seconds / (robot_ ? 1.0 : 1.5) * uniform(rng, 0.85, 1.15);
  }
  bool robot_;
  std::array<Trajectory, 2> arm_;
  HeadMotion head_;
  double pause_ = 0;  // idle time before the first motion
  double duration_s_ = 0;
};

/// How a hand or gripper holds an upright object of `radius` and `half_height`, as a
/// grasp-frame target (geometry/grasp_frame.h): the same for every embodiment and style, so a
/// human's recorded grasp frame at grasp time matches the robot's. From the front: approach
/// along world +x, jaws or thumb and fingers closing along world y, origin on the object's
/// axis at the robot's grasp height. Human "unaligned" differs by behaviour only: a wrist
/// twist about the object's axis in transport (outside the robot arm's reach).
struct GraspStyle {
  Eigen::Matrix3d R;         // grasp-frame orientation while holding
  Eigen::Vector3d approach;  // unit direction of the final approach
  Eigen::Vector3d offset;    // grasp origin relative to the object's centre at grasp
  double z = 0;              // grasp origin height above the table at grasp
  bool twists = false;       // whether transport twists the wrist (unaligned)
  bool steady_head = false;  // whether the head keeps to the task instead of glancing around (steady)
};
GraspStyle grasp_style(const std::string& embodiment, const std::string& style, double radius, double half_height);

/// The grasp-frame command that puts human hand `hand`'s palm at T_world_hand (rest poses,
/// pushes with a flat hand: poses described by the palm, not by a grasp).
Eigen::Matrix4d human_grasp_of_palm(int hand, const Eigen::Matrix4d& T_world_hand);
/// The grasp-frame command that puts human hand `hand`'s palm at p_world_palm, oriented as
/// when holding with `g` (rest poses of the grasping hand).
Eigen::Matrix4d human_palm_holding(int hand, const GraspStyle& g, const Eigen::Vector3d& p_world_palm);

/// bag-grocery's human grasp, not yet the robot's (from the front, the open hand's fingers
/// sweep into the neighbouring items): sideways, the right palm facing +y against the item,
/// fingers round its front ("unaligned": pointing back), as a grasp-frame target.
GraspStyle human_side_grasp(const std::string& style, double radius, double half_height);

/// Twist angle of an unaligned transport, uniform in [lo, hi] half-turns (0 for other styles).
double transport_twist(const GraspStyle& g, std::mt19937_64& rng, double lo = 0.6, double hi = 0.9);

}  // namespace egowam::sim::demo
