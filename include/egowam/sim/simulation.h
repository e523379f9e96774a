#pragma once
// One episode's live simulation: scene (appearance + task objects), task, embodiment
// (robot or human), stepped at a control rate over a finer physics step.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "egowam/sim/demonstrators/demonstrator.h"
#include "egowam/sim/human.h"
#include "egowam/sim/robot.h"
#include "egowam/sim/tasks/task.h"
#include "egowam/sim/world.h"

namespace egowam::sim {

/// Everything that determines an episode, so that the same spec gives the same episode.
struct EpisodeSpec {
  std::string task = "cup-on-saucer";
  std::string embodiment = "robot";  // robot | human
  std::string style = "default";     // demonstrator style
  std::string scenes = "lab";        // lab | wild
  bool novel_objects = false;        // ood: unseen object variants
  bool novel_scene = false;          // ood: novel appearance and table heights
  uint64_t seed = 0;
  int image_max = 256;               // off-screen buffer size
  /// Scale of the task's randomised object placement around its centre: 1 = the full ranges,
  /// 0 = every object at its range centre (the same random draws either way).
  double placement = 1.0;
};

/// The episode spec of evaluation episode `seed` of a split: "id" (seen objects and lab
/// scene, randomised poses), "wild" (the in-the-wild scenes and cups of the wild human data:
/// out of the robot data's distribution but inside the human data's, the paper's situation
/// with EgoVerse) or "ood" (fully novel: even seeds unseen objects in the lab; odd seeds seen
/// objects in novel scenes and table heights, outside the human data too), "wide" (the id
/// scenes on their own seeds, evaluated at another placement range: the study's spatial
/// generalisation split at the task's full range) or "calib" (the id scenes on seeds no other
/// split uses, from 8000000: calibration and the study's pilot). Always the robot.
EpisodeSpec split_episode(const std::string& task, const std::string& split, uint64_t seed);
/// The split names, for messages, and whether `name` is one.
inline constexpr const char* kSplitNames = "id, wild, ood, wide or calib";
bool is_split(const std::string& name);
/// The fixed seed list of a split: the first `count` seeds every method meets.
std::vector<uint64_t> split_seeds(const std::string& split, int count);

class Simulation {
 public:
  explicit Simulation(const EpisodeSpec& spec, double fps = 30.0);

  const EpisodeSpec& spec() const { return spec_; }
  World& world() { return *world_; }
  const World& world() const { return *world_; }
  Task& task() { return *task_; }
  Robot* robot() { return robot_ ? &*robot_ : nullptr; }
  Human* human() { return human_ ? &*human_ : nullptr; }
  double fps() const { return fps_; }
  int64_t frame() const { return frame_; }

  /// Sends a command to the embodiment (robot: IK onto servos; human: mocap and fingers).
  void apply(const Command& command);
  /// Advances one control step (1/fps) and updates the task's stages (not once the physics
  /// went unstable: the stages stay where the episode's own physics left them).
  void advance();
  /// Whether MuJoCo's physics went unstable in this episode (World::unstable).
  bool unstable() const { return world_->unstable(); }
  /// Every stage done and the task's success predicate true now, on physics that stayed stable.
  bool success() const;

  /// Readouts of the current state: T_world_ee for each arm, the grasp frame of every
  /// embodiment (robot: FK of the measured joints, eef_link between the jaw pads; human: the
  /// grasp frame of the palm body), and gripper values, the commanded normalised closure
  /// 0 open ... 1 closed (robot: gripper command; human: finger closure command).
  std::array<Eigen::Matrix4d, 2> ee_poses() const;
  std::array<double, 2> grippers() const;

 private:
  EpisodeSpec spec_;
  double fps_;
  int substeps_;
  int64_t frame_ = 0;
  std::unique_ptr<Task> task_;
  std::unique_ptr<World> world_;
  std::optional<Robot> robot_;
  std::optional<Human> human_;
};

}  // namespace egowam::sim
