#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <iostream>

#include "egowam/core/error.h"
#include "egowam/data/action_chunk.h"
#include "egowam/sim/env.h"
#include "egowam/sim/renderer.h"
#include "egowam/sim/demonstrators/demonstrator.h"
#include "egowam/sim/tasks/cup_on_saucer.h"

namespace egowam::sim {
namespace {

// The scripted demonstration of an id episode, without tracks.
DemoResult record_id_demo(const EpisodeSpec& spec, int image_size, bool wrist) {
  RecordOptions record;
  record.image_size = image_size;
  record.wrist = wrist;
  record.tracks.num_points = 0;
  return record_demonstration(spec, record);
}

EnvOptions env_options(int image_size, bool wrist, double max_duration_s = 20) {
  EnvOptions options;
  options.image_size = image_size;
  options.wrist = wrist;
  options.max_duration_s = max_duration_s;
  return options;
}

SimEnv make_env(int image_size, bool wrist, double max_duration_s = 20) {
  return SimEnv(env_options(image_size, wrist, max_duration_s));
}

// Replaying a demonstration's own recorded poses and grippers as ego-frame action chunks
// through reset/step completes the task.
TEST(SimEnv, ReplayingDemonstrationActionsSucceeds) {
  const uint64_t seed = split_seeds("id", 3)[2];
  EpisodeSpec spec = split_episode("cup-on-saucer", "id", seed);
  spec.image_max = 64;
  const DemoResult demo = record_id_demo(spec, 16, false);
  ASSERT_TRUE(demo.success);
  const Episode& ep = demo.episode;

  SimEnv env = make_env(16, false);
  Observation obs = env.reset("cup-on-saucer", "id", seed);
  EXPECT_EQ(env.stage(), 0);
  EXPECT_EQ(obs.ego_rgb.size(), 16u * 16u * 3u);
  const int k = 15;  // 0.5 s chunks at 30 Hz
  const double horizon = k / 30.0;
  const int T = static_cast<int>(ep.length());
  const Eigen::Matrix4d T_cam_world = ep.cameras.at("ego").T_world_cam[0].inverse();
  for (int t = 0; t + 1 < T && !env.done(); t += k) {
    std::vector<float> chunk;  // [k, 14]
    for (int i = 1; i <= k; ++i) {
      const int s = std::min(T - 1, t + i);
      const auto step = SimEnv::encode({T_cam_world * ep.T_world_ee_left[s], T_cam_world * ep.T_world_ee_right[s]},
                                       {ep.gripper[2 * s], ep.gripper[2 * s + 1]});
      chunk.insert(chunk.end(), step.begin(), step.end());
    }
    obs = env.step(chunk, k, horizon);
  }
  // Let the released cup settle.
  for (int i = 0; i < 10 && !env.done(); ++i) {
    std::vector<float> hold;
    const auto step = obs.proprio();
    for (int j = 0; j < 3; ++j) hold.insert(hold.end(), step.begin(), step.end());
    obs = env.step(hold, 3, 0.1);
  }
  EXPECT_TRUE(env.success());
  EXPECT_EQ(env.stage(), 3);
  EXPECT_DOUBLE_EQ(env.score(), 1.0);
}

// The same, at the rate and resolution a policy acts: each re-plan takes the chunk the data
// pipeline cuts at the current frame (k = 16 over the robot's 1.5 s horizon) and executes
// half of it. This is the ceiling of what behaviour cloning on these chunks can reach.
TEST(SimEnv, ReplayingTrainingChunksAtThePolicyRateSucceeds) {
  data::ChunkSpec spec;
  spec.k = 16;
  spec.horizon_s = 1.5;
  int successes = 0;
  const int episodes = 4;
  for (uint64_t seed : split_seeds("id", episodes)) {
    const DemoResult demo = record_id_demo(split_episode("cup-on-saucer", "id", seed), 16, false);
    ASSERT_TRUE(demo.success);
    const data::EpisodePoses poses(demo.episode, "demo");
    SimEnv env = make_env(16, false, 15);
    Observation obs = env.reset("cup-on-saucer", "id", seed);
    const int64_t last = poses.num_valid_frames(spec) - 1;
    while (!env.done()) {
      const int64_t t = std::min<int64_t>(obs.frame, last);
      obs = env.step(poses.action_chunk(t, spec), spec.k, spec.horizon_s, spec.horizon_s / 2);
    }
    successes += env.success() ? 1 : 0;
  }
  std::cout << "training-chunk replay: " << successes << "/" << episodes << " succeed\n";
  EXPECT_GE(successes, episodes - 1);
}

// What a policy sees at reset is what the demonstrations recorded at their first frame (same
// seed): ego and wrist images byte for byte, and the proprio of the recorded poses.
TEST(SimEnv, FirstObservationMatchesTheRecordedDemonstration) {
  const uint64_t seed = split_seeds("id", 2)[1];
  EpisodeSpec spec = split_episode("cup-on-saucer", "id", seed);
  spec.image_max = 64;
  const DemoResult demo = record_id_demo(spec, 32, true);
  SimEnv env = make_env(32, true);
  const Observation obs = env.reset(spec);
  const size_t frame = 32u * 32u * 3u;
  auto first = [&](const std::string& camera) {
    const auto& rgb = demo.episode.cameras.at(camera).rgb;
    return std::vector<uint8_t>(rgb.begin(), rgb.begin() + static_cast<std::ptrdiff_t>(frame));
  };
  EXPECT_EQ(obs.ego_rgb, first("ego"));
  EXPECT_EQ(obs.wrist_left_rgb, first("wrist_left"));
  EXPECT_EQ(obs.wrist_right_rgb, first("wrist_right"));
  const Eigen::Matrix4d T_cam_world = demo.episode.cameras.at("ego").T_world_cam[0].inverse();
  const auto recorded = SimEnv::encode({T_cam_world * demo.episode.T_world_ee_left[0], T_cam_world * demo.episode.T_world_ee_right[0]},
                                       {demo.episode.gripper[0], demo.episode.gripper[1]});
  const auto proprio = obs.proprio();
  for (size_t i = 0; i < proprio.size(); ++i) EXPECT_NEAR(proprio[i], recorded[i], 1e-4) << i;
}

// study.placement / --placement: the same draws, scaled about the ranges' centres.
TEST(SimEnv, PlacementScaleShrinksTheLayoutAboutItsCentre) {
  auto cup_at = [](uint64_t seed, double placement) {
    EpisodeSpec spec = split_episode("cup-on-saucer", "id", seed);
    spec.placement = placement;
    spec.image_max = 64;
    Simulation sim(spec);
    return dynamic_cast<const CupOnSaucer&>(sim.task()).layout().cup;
  };
  const Eigen::Vector3d centre(0.34, -0.15, 0);
  for (uint64_t seed : split_seeds("id", 3)) {
    const Eigen::Vector3d full = cup_at(seed, 1.0), half = cup_at(seed, 0.5), none = cup_at(seed, 0.0);
    EXPECT_NEAR(none.x(), centre.x(), 1e-12);
    EXPECT_NEAR(none.y(), centre.y(), 1e-12);
    EXPECT_NEAR(half.x() - centre.x(), 0.5 * (full.x() - centre.x()), 1e-12);
    EXPECT_NEAR(half.y() - centre.y(), 0.5 * (full.y() - centre.y()), 1e-12);
  }
  EpisodeSpec bad = split_episode("cup-on-saucer", "id", 1);
  bad.placement = 1.5;
  EXPECT_THROW(Simulation{bad}, Error);
}

// Every reset builds a scene and a renderer; the renderer takes the GL context the last one
// left (sim/renderer.h spare_gl_contexts) and draws the same bytes as in a context of its own.
TEST(SimEnv, AReusedGlContextDrawsTheSameImagesAsAFreshOne) {
  const uint64_t seed = split_seeds("id", 2)[1], other = split_seeds("id", 2)[0];
  // Environments that take up every spare context of their size, until one makes a fresh one.
  std::vector<std::unique_ptr<SimEnv>> holders;
  std::unique_ptr<SimEnv> first;
  Observation fresh;
  while (!first) {
    ASSERT_LE(holders.size(), 16u) << "more spare contexts than the renderer keeps";
    auto env = std::make_unique<SimEnv>(env_options(32, true));
    const size_t before = spare_gl_contexts();
    Observation obs = env->reset("cup-on-saucer", "id", seed);
    if (spare_gl_contexts() == before) {
      first = std::move(env);
      fresh = std::move(obs);
    } else {
      holders.push_back(std::move(env));
    }
  }
  const size_t spares = spare_gl_contexts();
  first.reset();  // its context becomes a spare
  EXPECT_EQ(spare_gl_contexts(), spares + 1);
  SimEnv env = make_env(32, true);
  const Observation reused = env.reset("cup-on-saucer", "id", seed);
  EXPECT_EQ(spare_gl_contexts(), spares) << "the new renderer made a context of its own";
  EXPECT_EQ(reused.ego_rgb, fresh.ego_rgb);
  EXPECT_EQ(reused.wrist_left_rgb, fresh.wrist_left_rgb);
  EXPECT_EQ(reused.wrist_right_rgb, fresh.wrist_right_rgb);
  const Observation again = env.reset("cup-on-saucer", "id", other);  // the same context, another scene
  EXPECT_NE(again.ego_rgb, reused.ego_rgb) << "two episodes' scenes should differ";
}

TEST(SimEnv, RejectsMalformedChunks) {
  EnvOptions options;
  options.image_size = 16;
  options.wrist = false;
  SimEnv env(options);
  env.reset("cup-on-saucer", "ood", split_seeds("ood", 1)[0]);
  EXPECT_THROW(env.step(std::vector<float>(13, 0.f), 1, 0.5), Error);
  EXPECT_THROW(env.reset("no-such-task", "id", 1), Error);
  EXPECT_THROW(env.reset("cup-on-saucer", "train", 1), Error);
}

// Physics that blows up (here a NaN velocity; in the wild, a flailing untrained policy) ends
// the episode as a failure: MuJoCo resets the state to the model's defaults itself, so the
// stage stays where the episode's own physics left it. MuJoCo's warning is one line of our log,
// not its own print to stdout and MUJOCO_LOG.TXT in the working folder.
TEST(SimEnv, UnstablePhysicsEndsTheEpisodeAsAFailure) {
  EnvOptions options;
  options.image_size = 16;
  options.wrist = false;
  SimEnv env(options);
  Observation obs = env.reset("cup-on-saucer", "id", 1);
  const auto p = obs.proprio();
  std::vector<float> hold;
  for (int i = 0; i < 10; ++i) hold.insert(hold.end(), p.begin(), p.end());
  env.step(hold, 10, 1.0);
  EXPECT_FALSE(env.unstable());
  EXPECT_FALSE(env.done());
  const int stage = env.stage();
  env.simulation().world().data()->qvel[0] = std::nan("");
  std::filesystem::remove("MUJOCO_LOG.TXT");  // MuJoCo's own warning would append to it
  ::testing::internal::CaptureStdout();
  ::testing::internal::CaptureStderr();
  env.step(hold, 10, 1.0);
  const std::string out = ::testing::internal::GetCapturedStdout(), err = ::testing::internal::GetCapturedStderr();
  EXPECT_TRUE(env.unstable());
  EXPECT_TRUE(env.done());
  EXPECT_FALSE(env.success());
  EXPECT_EQ(env.stage(), stage);
  EXPECT_NE(err.find("mujoco: Nan, Inf or huge value in Q"), std::string::npos) << err;
  EXPECT_EQ(out.find("WARNING"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists("MUJOCO_LOG.TXT"));
  env.reset("cup-on-saucer", "id", 1);  // the next episode is stable again
  EXPECT_FALSE(env.unstable());
}

TEST(SimEnv, ProprioRoundTripsThroughTheActionLayout) {
  EnvOptions options;
  options.image_size = 16;
  SimEnv env(options);
  Observation obs = env.reset("cup-on-saucer", "id", 1);
  EXPECT_EQ(obs.wrist_right_rgb.size(), 16u * 16u * 3u);
  // Holding the current pose keeps the arms where they are.
  const auto p = obs.proprio();
  std::vector<float> hold;
  for (int i = 0; i < 10; ++i) hold.insert(hold.end(), p.begin(), p.end());
  Observation next = env.step(hold, 10, 1.0);
  for (int a = 0; a < 2; ++a)
    EXPECT_LT((next.T_cam_ee[a].block<3, 1>(0, 3) - obs.T_cam_ee[a].block<3, 1>(0, 3)).norm(), 0.01);
  EXPECT_EQ(next.frame, 30);
}

// Each task's default evaluation time limit leaves the robot demonstrator at least half again
// its duration on the split's first episodes, and bag-grocery's is the longer one.
TEST(SimEnv, TaskTimeLimitsCoverTheRobotDemonstrations) {
  for (const std::string& task : task_names()) {
    const double limit = make_task(task)->time_limit_s();
    double longest = 0;
    for (uint64_t seed : split_seeds("id", 8)) {
      EpisodeSpec spec = split_episode(task, "id", seed);
      spec.image_max = 16;
      Simulation sim(spec);
      std::mt19937_64 rng(seed);
      longest = std::max(longest, make_demonstrator(sim.task(), "robot", "default", rng)->duration_s());
    }
    EXPECT_GE(limit, 1.5 * longest) << task << ": limit " << limit << " s, longest robot demo " << longest << " s";
    EXPECT_LE(limit, 3.0 * longest) << task;
  }
  EXPECT_GT(make_task("bag-grocery")->time_limit_s(), make_task("cup-on-saucer")->time_limit_s());
}

}  // namespace
}  // namespace egowam::sim
