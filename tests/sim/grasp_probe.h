#pragma once
// Runs one scripted cup-on-saucer demonstration (no images) and reads, at grasp time, the
// recorded end-effector pose relative to the cup, and the recorded gripper at first contact.
#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace egowam::sim::testing {

struct GraspProbe {
  bool grasped = false;       // the right gripper command reached 1
  bool success = false;       // the episode succeeded
  Eigen::Vector3d p_cup_ee;   // right EE origin minus the cup's base centre, world axes (m)
  Eigen::Matrix3d R_world_ee;  // right EE orientation at grasp time
  double grip_at_contact = -1;  // recorded right gripper at the first frame the cup is touched
};

/// Grasp time: the first frame whose recorded right gripper (the closure command) is 1, i.e.
/// the end of closing. Lab scene, seed `seed`, 30 fps, the recorder's frame order.
GraspProbe probe_grasp(const std::string& embodiment, const std::string& style, uint64_t seed,
                       const std::string& scenes = "lab");

struct Summary {
  double mean = 0, sd = 0, max = 0, max_abs = 0;
};
Summary summarise(const std::vector<double>& values);

/// Robot and human (default and unaligned) episodes with seeds 700.. (same lab scene and cup):
/// the human's grasp frame at grasp time relative to the cup matches the robot's within 5 mm
/// and 5 degrees, and the recorded grippers at first contact agree. Prints mean, sd and max
/// per style (`report`: also per seed).
void expect_grasps_match_the_robot(int episodes, bool report);

}  // namespace egowam::sim::testing
