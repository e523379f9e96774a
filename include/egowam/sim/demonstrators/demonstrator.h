#pragma once
// Scripted demonstrators: per control step, where each hand/end-effector should be, how
// closed its gripper or fingers are, and where the head (ego camera) looks.
#include <Eigen/Core>

#include <array>
#include <memory>
#include <random>
#include <string>

#include "egowam/sim/tasks/task.h"

namespace egowam::sim {

/// What an embodiment is asked to do at one control step. Index 0 is left, 1 right.
struct Command {
  std::array<Eigen::Matrix4d, 2> T_world_target;  // grasp frame (robot: eef_link; human: Human's grasp frame)
  std::array<double, 2> grip = {0, 0};             // closure command: 0 open, 1 closed
  Eigen::Matrix4d T_world_head = Eigen::Matrix4d::Identity();  // MuJoCo camera convention
};

class Demonstrator {
 public:
  virtual ~Demonstrator() = default;
  /// The command at time t (seconds from the episode start).
  virtual Command command(double t_s) const = 0;
  /// When the script ends (the episode runs a little longer to let objects settle).
  virtual double duration_s() const = 0;
  /// Whether the script moves each arm or hand (0 left, 1 right) at all; an unused one
  /// stays at its rest pose with an open gripper for the whole episode.
  virtual std::array<bool, 2> uses() const { return {true, true}; }
};

/// Demonstrator styles: robot "default"; human "default" (the robot's grasp, ~1.5x faster,
/// moving head), "unaligned" (the same grasp with a wrist twist about the object's axis in
/// transport: poses the robot cannot execute), "steady" (the default one with the head on the
/// task: no glances away while carrying; the same random draws as default).
std::unique_ptr<Demonstrator> make_demonstrator(const Task& task, const std::string& embodiment,
                                                const std::string& style, std::mt19937_64& rng);

/// The static ego camera mount of the robot (MuJoCo camera convention).
Eigen::Matrix4d robot_head_pose();

}  // namespace egowam::sim
