// A policy trained on a few simulator demonstrations behaves better than a random one: the
// ordering the whole pipeline (collect -> stats -> loader -> train -> checkpoint -> policy ->
// simulator) must produce, at smoke sizes so it runs in CI.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>

#include <unistd.h>

#include "egowam/core/config.h"
#include "egowam/core/fs.h"
#include "egowam/data/normalizer.h"
#include "egowam/model/checkpoint.h"
#include "egowam/model/model_config.h"
#include "egowam/model/wam.h"
#include "egowam/policy/policy.h"
#include "egowam/sim/collect.h"
#include "egowam/sim/env.h"
#include "egowam/sim/simulation.h"
#include "egowam/sim/world.h"
#include "egowam/train/trainer.h"

namespace egowam::eval {
namespace {

namespace stdfs = std::filesystem;

struct Behaviour {
  double reach_m = 0;  // mean over episodes of the closest the right jaws came to the cup
  double score = 0;    // mean normalised sub-task score
};

// Rolls `checkpoint` out on the first `episodes` id seeds for `seconds` each.
Behaviour roll_out(const std::string& checkpoint, int episodes, double seconds) {
  policy::PolicyOptions po;
  po.seed = 7;
  policy::Policy policy = policy::Policy::load(checkpoint, po);
  sim::EnvOptions eo;
  eo.image_size = 64;
  eo.wrist = true;
  eo.max_duration_s = seconds;
  sim::SimEnv env(eo);
  Behaviour b;
  for (uint64_t seed : sim::split_seeds("id", episodes)) {
    policy.reseed(seed);
    sim::Observation obs = env.reset("cup-on-saucer", "id", seed);
    double closest = 1e9;
    while (!env.done()) {
      policy::Observation p;
      p.embodiment = "robot";
      p.ego = {obs.ego_rgb.data(), obs.height, obs.width};
      p.wrist = {{obs.wrist_left_rgb.data(), obs.height, obs.width}, {obs.wrist_right_rgb.data(), obs.height, obs.width}};
      auto proprio = obs.proprio();
      p.proprio.assign(proprio.begin(), proprio.end());
      auto chunk = policy.act(p);
      obs = env.step(chunk.values, static_cast<int>(chunk.steps), 1.5, 0.75);
      const sim::World& world = env.simulation().world();
      const Eigen::Vector3d cup = world.body_pose(world.body("cup")).block<3, 1>(0, 3);
      const Eigen::Vector3d ee = (obs.T_world_cam * obs.T_cam_ee[1]).block<3, 1>(0, 3);
      closest = std::min(closest, (ee - cup).norm());
    }
    b.reach_m += closest / episodes;
    b.score += env.score() / episodes;
  }
  return b;
}

TEST(PolicyLearning, TrainedPolicyReachesTheCupCloserThanARandomPolicy) {
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_learning_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  sim::CollectOptions co;
  co.episodes = 6;
  co.out = fs::join(dir, "robot");
  co.seed = 300;
  co.record.image_size = 64;
  co.record.wrist = true;
  co.record.tracks.num_points = 0;
  sim::collect(co);

  Config config = Config::load("smoke");
  YAML::Node robot_only(YAML::NodeType::Map);
  robot_only["robot"] = YAML::Clone(config.root()["model"]["embodiments"]["robot"]);
  config.set_node("model.embodiments", robot_only);
  config.set("train.data.robot", co.out);
  config.set("train.steps", 400);
  config.set("train.batch.robot", 16);
  config.set("train.log_every", 100);
  auto trained = train::train(config, fs::join(dir, "run"));

  // The random policy: the same network, untrained (seeded initialisation), same normaliser.
  torch::manual_seed(1);
  model::Wam untrained(model::ModelConfig::from_config(config), /*with_world_head=*/false);
  const std::string random_dir = fs::join(dir, "random");
  model::save_checkpoint(random_dir, *untrained, config,
                         data::NormalizerStats::load(fs::join(trained.checkpoint, "stats.json")));

  const Behaviour learned = roll_out(trained.checkpoint, 3, 4.0);
  const Behaviour random = roll_out(random_dir, 3, 4.0);
  RecordProperty("trained_reach_m", std::to_string(learned.reach_m));
  RecordProperty("random_reach_m", std::to_string(random.reach_m));
  std::cout << "closest approach of the right jaws to the cup: trained " << learned.reach_m << " m (score "
            << learned.score << "), random " << random.reach_m << " m (score " << random.score << ")\n";
  EXPECT_LT(learned.reach_m, random.reach_m);
  EXPECT_GE(learned.score, random.score);
  stdfs::remove_all(dir);
}

}  // namespace
}  // namespace egowam::eval
