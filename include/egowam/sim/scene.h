#pragma once
// Scene description (table, lighting, distractors, task objects, embodiment) and its MJCF.
//
// World frame: z up, metres. The robot (or the human wearer) stands at the -x side of a
// table and faces +x. The right arm is at y < 0, the left arm at y > 0. The ego camera is
// the MuJoCo camera "ego" on the mocap body "head".
#include <Eigen/Core>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace egowam::sim {

inline constexpr double kLabTableZ = 0.75;    // lab table top
/// Arm bases stand at the table's edge, below its top: the ARX5 shoulder is only 0.1 m above
/// its base, and a horizontal front grasp near the table needs the shoulder above the object.
inline constexpr double kArmBaseZ = 0.62;
inline constexpr double kArmBaseY = 0.27;     // |y| of each arm base
inline constexpr double kJawOpenMax = 0.045;  // jaw travel per side (m); 0 = closed

/// A rigid object: free-moving (task objects) or fixed to the world (distractors).
struct ObjectSpec {
  std::string name;
  std::string shape = "cylinder";     // cylinder | box | sphere
  Eigen::Vector3d size{0.03, 0.045, 0};  // MJCF half-sizes: cylinder (r, half-h), box (hx, hy, hz)
  Eigen::Vector4d rgba{0.8, 0.2, 0.2, 1};
  Eigen::Vector3d pos{0, 0, 0};       // centre, world frame
  double yaw = 0;
  double mass = 0.1;
  bool free = true;
  double solref = 0;  // contact time constant (s); 0 = the scene default (stiff)
};

/// Appearance and layout of one scene, independent of the task's object placement.
struct SceneSpec {
  std::string embodiment = "robot";  // robot | human
  std::string name = "lab";          // lab | wild
  double table_height = kLabTableZ;  // top surface z
  Eigen::Vector4d table_rgba{0.55, 0.5, 0.45, 1};
  Eigen::Vector4d table_rgba2{0.55, 0.5, 0.45, 1};  // checker second colour (== first: plain)
  Eigen::Vector4d floor_rgba{0.3, 0.3, 0.32, 1};
  Eigen::Vector4d skin_rgba{0.87, 0.68, 0.55, 1};  // human hands
  Eigen::Vector3d light_dir{0.3, 0.2, -1};
  double light_diffuse = 0.7;
  double ambient = 0.3;
  std::vector<ObjectSpec> objects;  // task objects and distractors
  std::string task_mjcf;            // extra worldbody MJCF of a task (articulated fixtures)
  int image_max = 256;              // off-screen buffer size (max render width/height)
  double placement = 1.0;           // task placement range scale (EpisodeSpec::placement)
  double timestep = 1.0 / 480.0;    // physics step (16 per 30 Hz control step)
};

/// Draws the appearance of a scene. `scenes`: "lab" (the robot lab: one look) or "wild"
/// (table colours and textures, lighting, table heights, distractors). `novel` selects the
/// held-out appearance ranges used by the ood split.
SceneSpec sample_scene(const std::string& embodiment, const std::string& scenes, bool novel, std::mt19937_64& rng);

/// The MJCF document for a scene.
std::string build_mjcf(const SceneSpec& spec);

/// The constraints (`<size njmax>`) and MuJoCo stack (`<size nstack>`, mjtNum values) every scene
/// reserves: far above what an episode uses (mjData::maxuse_efc and maxuse_stack, checked by the
/// SceneMemory test), far below the 3000 and ~5 njmax^2 whose zeroing cost 40 % of an evaluation.
inline constexpr int kSceneConstraints = 1000;
inline constexpr int kSceneStack = 2'000'000;

/// Uniform draw in [lo, hi).
double uniform(std::mt19937_64& rng, double lo, double hi);

}  // namespace egowam::sim
