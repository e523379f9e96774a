#include "egowam/sim/simulation.h"

#include <random>

#include "egowam/core/error.h"
#include "egowam/core/runtime.h"

namespace egowam::sim {

bool is_split(const std::string& name) {
  return name == "id" || name == "wild" || name == "ood" || name == "wide" || name == "calib";
}

EpisodeSpec split_episode(const std::string& task, const std::string& split, uint64_t seed) {
  EpisodeSpec spec;
  spec.task = task;
  spec.embodiment = "robot";
  spec.seed = seed;
  // wide: the lab at the placement range the evaluation asks for (the study: the task's full
  // range); calib: the lab on seeds no split uses (calibration and the study's pilot).
  if (split == "id" || split == "wide" || split == "calib") return spec;
  if (split == "wild") {
    spec.scenes = "wild";
    return spec;
  }
  check(split == "ood", "sim: split must be ", kSplitNames, ", got '", split, "'");
  if (seed % 2 == 0) {
    spec.novel_objects = true;
  } else {
    spec.scenes = "wild";
    spec.novel_scene = true;
  }
  return spec;
}

std::vector<uint64_t> split_seeds(const std::string& split, int count) {
  check(is_split(split), "sim: split must be ", kSplitNames, ", got '", split, "'");
  const uint64_t base = split == "id"     ? 1'000'000
                        : split == "ood"  ? 2'000'000
                        : split == "wild" ? 3'000'000
                        : split == "wide" ? 4'000'000
                                          : 8'000'000;  // calib: the seeds earlier calibrations used
  std::vector<uint64_t> seeds;
  for (int i = 0; i < count; ++i) seeds.push_back(base + static_cast<uint64_t>(i));
  return seeds;
}

Simulation::Simulation(const EpisodeSpec& spec, double fps) : spec_(spec), fps_(fps) {
  // Appearance and layout draw from their own streams so each is reproducible on its own.
  std::mt19937_64 scene_rng(derive_seed(spec.seed, "sim/scene"));
  std::mt19937_64 layout_rng(derive_seed(spec.seed, "sim/layout/" + spec.task));
  SceneSpec scene = sample_scene(spec.embodiment, spec.scenes, spec.novel_scene, scene_rng);
  scene.image_max = spec.image_max;
  check(spec.placement >= 0 && spec.placement <= 1, "sim: placement scale must be in [0, 1], got ", spec.placement);
  scene.placement = spec.placement;
  task_ = make_task(spec.task);
  task_->populate(scene, spec.novel_objects, layout_rng);
  world_ = std::make_unique<World>(scene);
  substeps_ = world_->substeps_per_frame(fps);
  if (spec.embodiment == "robot") {
    robot_.emplace(*world_);
    robot_->reset();
    world_->set_mocap(world_->body("head"), robot_head_pose());
  } else {
    human_.emplace(*world_);
  }
  world_->forward();
}

void Simulation::apply(const Command& c) {
  if (robot_) {
    for (int a = 0; a < 2; ++a) {
      robot_->command_pose(a, c.T_world_target[a]);
      robot_->command_gripper(a, c.grip[a]);
    }
    world_->set_mocap(world_->body("head"), c.T_world_head);
  } else {
    // The first command places the hands where the script starts (no jump through the scene).
    for (int h = 0; h < 2; ++h) {
      if (frame_ == 0) human_->place_hand(h, c.T_world_target[h]);
      human_->command_hand(h, c.T_world_target[h], c.grip[h]);
    }
    human_->set_head(c.T_world_head);
  }
}

void Simulation::advance() {
  world_->step(substeps_);
  // Keep derived quantities (cameras, sites, contacts) in sync with the new state.
  mj_forward(world_->model(), world_->data());
  if (!world_->unstable()) task_->update(*world_);
  ++frame_;
}

bool Simulation::success() const {
  return !unstable() && task_->success(*world_) && task_->stage() == static_cast<int>(task_->stage_names().size());
}

std::array<Eigen::Matrix4d, 2> Simulation::ee_poses() const {
  if (robot_) return robot_->fk(robot_->joints());
  return {human_->grasp_pose(0), human_->grasp_pose(1)};
}

std::array<double, 2> Simulation::grippers() const {
  if (robot_) return {robot_->gripper_command(0), robot_->gripper_command(1)};
  return {human_->closure_command(0), human_->closure_command(1)};
}

}  // namespace egowam::sim
