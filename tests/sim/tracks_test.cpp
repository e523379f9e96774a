#include <gtest/gtest.h>

#include "egowam/core/runtime.h"
#include "egowam/sim/recorder.h"

namespace egowam::sim {
namespace {

// A human episode: the head camera moves, the hand carries the cup to the saucer.
TEST(Tracks, StaticPointsStayFixedAndObjectPointsFollowTheObject) {
  EpisodeSpec spec;
  spec.embodiment = "human";
  spec.seed = 3;
  spec.image_max = 64;
  Simulation sim(spec);
  std::mt19937_64 rng(derive_seed(spec.seed, "test/demo"));
  auto demo = make_demonstrator(sim.task(), "human", "default", rng);
  std::vector<SimState> states;
  const int frames = static_cast<int>(demo->duration_s() * sim.fps());
  for (int f = 0; f < frames; ++f) {
    sim.apply(demo->command(f / sim.fps()));
    mj_kinematics(sim.world().model(), sim.world().data());
    states.push_back(save_state(sim.world()));
    sim.advance();
  }
  World& world = sim.world();
  TrackOptions options;
  options.num_points = 400;
  options.query_every = 40;
  std::vector<int> body;
  const Tracks tracks = ground_truth_tracks(world, states, world.camera("ego"), 32, 32, options, 9, &body);
  const int N = tracks.num_points, T = frames;
  ASSERT_EQ(tracks.xyz_world.size(), static_cast<size_t>(T) * N * 3);
  const int cup = world.body("cup");
  auto xyz = [&](int t, int i) {
    const float* p = &tracks.xyz_world[3 * (static_cast<size_t>(t) * N + i)];
    return Eigen::Vector3d(p[0], p[1], p[2]);
  };
  int on_static = 0, on_cup = 0;
  for (int i = 0; i < N; ++i) {
    // Each point was seen where it was queried.
    EXPECT_EQ(tracks.visible[static_cast<size_t>(tracks.query_t[i]) * N + i], 1) << i;
    if (body[i] == 0) {
      ++on_static;
      for (int t = 0; t < T; ++t) EXPECT_LT((xyz(t, i) - xyz(0, i)).norm(), 1e-6);
    }
    if (body[i] == cup) {
      ++on_cup;
      // Rigidly attached: constant in the cup's frame, and carried with the cup.
      restore_kinematics(world, states[0]);
      const Eigen::Matrix4d T0 = world.body_pose(cup);
      const Eigen::Vector3d p0 = T0.block<3, 3>(0, 0).transpose() * (xyz(0, i) - T0.block<3, 1>(0, 3));
      restore_kinematics(world, states[T - 1]);
      const Eigen::Matrix4d T1 = world.body_pose(cup);
      const Eigen::Vector3d p1 = T1.block<3, 3>(0, 0).transpose() * (xyz(T - 1, i) - T1.block<3, 1>(0, 3));
      EXPECT_LT((p1 - p0).norm(), 1e-5);
      EXPECT_GT((xyz(T - 1, i) - xyz(0, i)).norm(), 0.05);
    }
  }
  EXPECT_GT(on_static, 10);
  EXPECT_GT(on_cup, 0);
  // What each point lies on: the world body static, the cup an object, the hands the agent.
  ASSERT_EQ(tracks.part.size(), static_cast<size_t>(N));
  int on_hand = 0;
  for (int i = 0; i < N; ++i) {
    const std::string name = mj_id2name(world.model(), mjOBJ_BODY, body[i]) ? mj_id2name(world.model(), mjOBJ_BODY, body[i]) : "";
    const auto part = static_cast<TrackPart>(tracks.part[i]);
    if (body[i] == 0) {
      EXPECT_EQ(part, TrackPart::kStatic) << i;
    }
    if (body[i] == cup) {
      EXPECT_EQ(part, TrackPart::kObject) << i;
    }
    if (name.rfind("hand_", 0) == 0) {
      EXPECT_EQ(part, TrackPart::kAgent) << name;
      ++on_hand;
    }
  }
  EXPECT_GT(on_hand, 0);  // the hands are in view as they carry the cup
  // The head moved during the episode.
  restore_kinematics(world, states[0]);
  const Eigen::Matrix4d cam0 = world.camera_pose(world.camera("ego"));
  restore_kinematics(world, states[T - 1]);
  EXPECT_GT((world.camera_pose(world.camera("ego")) - cam0).norm(), 0.02);
}

}  // namespace
}  // namespace egowam::sim
