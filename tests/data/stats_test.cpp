#include "egowam/data/stats.h"

#include <gtest/gtest.h>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/dataset.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/episode_store.h"
#include "egowam/geometry/rotation.h"
#include "test_episodes.h"

namespace egowam::data {
namespace {

using testing::Motion;
using testing::sample_episode;

Episode wobbling_episode(int seed, const std::string& embodiment, int frames) {
  Motion motion;
  const double a = 0.1 * seed;
  motion.T_world_cam = [a](double s) { return geo::SE3(geo::rot_z(0.3 * std::sin(s + a)), Eigen::Vector3d(0, 0, 1.5)); };
  motion.T_world_ee_left = [a](double s) {
    return geo::SE3(geo::rot_x(std::sin(2 * s + a)), Eigen::Vector3d(0.3 * std::cos(s + a), 0.1 * s, 0.8));
  };
  motion.T_world_ee_right = [a](double s) { return geo::SE3(geo::rot_y(0.5 * s - a), Eigen::Vector3d(-0.3, a, 0.7)); };
  motion.gripper_left = [a](double s) { return s > 1.0 + a ? 1.0 : 0.0; };
  return sample_episode(motion, seed % 2 ? 30 : 15, frames, embodiment);
}

std::vector<EpisodeSource> make_sources(std::vector<Episode>& episodes) {
  std::vector<EpisodeSource> sources;
  for (size_t i = 0; i < episodes.size(); ++i) {
    const Episode* episode = &episodes[i];
    sources.push_back({"ep_" + std::to_string(i) + ".h5", episode->meta.embodiment, [episode] { return *episode; }});
  }
  return sources;
}

TEST(Stats, MatchBruteForcePerEmbodiment) {
  std::vector<Episode> episodes;
  for (int i = 0; i < 6; ++i) episodes.push_back(wobbling_episode(i, i < 4 ? "robot" : "human", 60));
  const auto sources = make_sources(episodes);
  std::map<std::string, ChunkSpec> specs = {{"robot", {1.5, 8, RotationRep::kYpr}},
                                            {"human", {1.0, 8, RotationRep::kYpr}}};
  StatsOptions options;
  options.quantiles = QuantileOptions{16, 256};  // force narrowing passes
  const NormalizerStats stats = compute_stats(sources, specs, options, "ds");

  for (const auto& [embodiment, spec] : specs) {
    // Brute force: every chunk step and every proprio row of that embodiment.
    std::vector<std::vector<float>> action(spec.dims()), proprio(spec.dims());
    for (const auto& episode : episodes) {
      if (episode.meta.embodiment != embodiment) continue;
      const EpisodePoses poses(episode, "x");
      for (int64_t t = 0; t < poses.num_valid_frames(spec); ++t) {
        const auto chunk = poses.action_chunk(t, spec);
        for (int i = 0; i < spec.k; ++i) {
          for (int d = 0; d < spec.dims(); ++d) action[d].push_back(chunk[i * spec.dims() + d]);
        }
        const auto state = poses.proprio(t, spec.rotation);
        for (int d = 0; d < spec.dims(); ++d) proprio[d].push_back(state[d]);
      }
    }
    const QuantileRange& a = stats.at(embodiment, "action");
    const QuantileRange& p = stats.at(embodiment, "proprio");
    EXPECT_EQ(a.count, static_cast<int64_t>(action[0].size()));
    EXPECT_EQ(p.count, static_cast<int64_t>(proprio[0].size()));
    for (int d = 0; d < spec.dims(); ++d) {
      EXPECT_DOUBLE_EQ(a.q01[d], percentile_linear(action[d], 0.01)) << embodiment << " " << d;
      EXPECT_DOUBLE_EQ(a.q99[d], percentile_linear(action[d], 0.99)) << embodiment << " " << d;
      EXPECT_DOUBLE_EQ(p.q01[d], percentile_linear(proprio[d], 0.01)) << embodiment << " " << d;
      EXPECT_DOUBLE_EQ(p.q99[d], percentile_linear(proprio[d], 0.99)) << embodiment << " " << d;
    }
  }
  EXPECT_EQ(stats.attributes.at("rotation"), "ypr");
  EXPECT_EQ(stats.attributes.at("horizon_s.robot"), "1.500000");
  const std::string table = format_stats_table(stats);
  EXPECT_NE(table.find("left.yaw"), std::string::npos);
  EXPECT_NE(table.find("human"), std::string::npos);
}

TEST(Stats, IdleDimensionsAreDegenerateAndEveryNormalisedValueIsBounded) {
  // The right arm never moves and its gripper settles from 0 to 9e-5 in the first frames,
  // like the simulator human's idle hand: below the floors, so degenerate.
  std::vector<Episode> episodes;
  for (int i = 0; i < 3; ++i) {
    Motion motion;
    motion.T_world_cam = [](double) { return geo::SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1.5)); };
    motion.T_world_ee_left = [i](double s) {
      return geo::SE3(geo::rot_z(0.4 * s) * geo::rot_y(0.3 * s) * geo::rot_x(0.2 * s),
                      Eigen::Vector3d(0.2 * s + 0.01 * i, 0.1 * s, 0.8 + 0.05 * s));
    };
    motion.gripper_left = [](double s) { return s > 1.0 ? 1.0 : 0.0; };
    motion.T_world_ee_right = [](double) { return geo::SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-0.3, 0, 0.7)); };
    motion.gripper_right = [](double s) { return s < 0.1 ? 0.0 : 9e-5; };
    episodes.push_back(sample_episode(motion, 30, 60, "human"));
  }
  const auto sources = make_sources(episodes);
  const ChunkSpec spec{1.0, 8, RotationRep::kYpr};
  const NormalizerStats stats = compute_stats(sources, {{"human", spec}}, StatsOptions{}, "ds");
  const QuantileRange& a = stats.at("human", "action");
  // Right arm: xyz (7..9), ypr (10..12), gripper (13) all idle; the left arm moves in every dim.
  EXPECT_EQ(a.degenerate_dims(), (std::vector<int64_t>{7, 8, 9, 10, 11, 12, 13}));
  EXPECT_DOUBLE_EQ(a.clip, 2.0);
  EXPECT_NE(format_stats_table(stats).find("right.gripper"), std::string::npos);
  for (const auto& episode : episodes) {
    const EpisodePoses poses(episode, "x");
    for (int64_t t = 0; t < poses.num_valid_frames(spec); ++t) {
      auto chunk = poses.action_chunk(t, spec);
      a.normalize(chunk.data(), spec.k);
      for (float v : chunk) ASSERT_LE(std::abs(v), 2.0f) << t;
    }
  }
  Config config = Config::from_string("data: {stats: {floor: {position: -1}}}", "c.yaml");
  EXPECT_THROW(StatsOptions::from_config(config), Error);
}

// Frames where an arm is not tracked (pose/tracked, e.g. a hand the Aria tracker lost) hold
// meaningless poses: chunks over them count for neither that arm's action nor its proprio
// statistics, as the loader leaves them out of that arm's loss; the other arm keeps every chunk.
TEST(Stats, UntrackedArmFramesAreLeftOutOfThatArmsStatistics) {
  std::vector<Episode> clean, lost, unmarked;
  for (int i = 0; i < 4; ++i) {
    Episode ep = wobbling_episode(i, "human", 60);
    clean.push_back(ep);
    ep.tracked.assign(static_cast<size_t>(2 * ep.length()), 1);
    for (int f = 20; f < 26; ++f) {
      ep.T_world_ee_left[static_cast<size_t>(f)](0, 3) = 50.0;  // far off: a tracker glitch
      ep.tracked[static_cast<size_t>(2 * f)] = 0;
    }
    lost.push_back(ep);
    ep.tracked.clear();  // the same glitch, not marked
    unmarked.push_back(ep);
  }
  const ChunkSpec spec{1.0, 8, RotationRep::kYpr};
  auto stats_of = [&](std::vector<Episode>& episodes) {
    return compute_stats(make_sources(episodes), {{"human", spec}}, StatsOptions{}, "ds");
  };
  const NormalizerStats with_clean = stats_of(clean), with_lost = stats_of(lost), with_unmarked = stats_of(unmarked);
  for (const char* q : {"action", "proprio"}) {
    EXPECT_GT(with_unmarked.at("human", q).q99[0], 10.0) << q;  // the glitch is in the data
    EXPECT_LT(with_lost.at("human", q).q99[0], 1.0) << q;       // and left out when marked
    for (int d = 7; d < 14; ++d)  // the right arm is tracked throughout: untouched
      EXPECT_EQ(with_lost.at("human", q).q99[d], with_clean.at("human", q).q99[d]) << q << " " << d;
  }
  // An arm tracked nowhere has no rows: its dimensions are degenerate, not an error.
  for (auto& ep : lost)
    for (size_t f = 0; f < static_cast<size_t>(ep.length()); ++f) ep.tracked[2 * f] = 0;
  const NormalizerStats never = stats_of(lost);
  const QuantileRange& a = never.at("human", "action");
  for (int d = 0; d < 7; ++d) EXPECT_TRUE(a.is_degenerate(d)) << d;
  for (int d = 7; d < 9; ++d) EXPECT_FALSE(a.is_degenerate(d)) << d;  // right x, y move (z is fixed)
}

TEST(Stats, MissingEmbodimentAndShortEpisodeAreErrors) {
  std::vector<Episode> episodes = {wobbling_episode(1, "robot", 60)};
  const auto sources = make_sources(episodes);
  try {
    compute_stats(sources, {{"human", ChunkSpec{}}}, StatsOptions{}, "datasets/sim");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("datasets/sim: no episodes of embodiment 'human'"), std::string::npos)
        << e.what();
  }
  try {
    compute_stats(sources, {{"robot", ChunkSpec{3.0, 4, RotationRep::kYpr}}}, StatsOptions{}, "ds");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("ep_0.h5"), std::string::npos) << e.what();
  }
}

TEST(Stats, SpecsFromConfig) {
  Config config = Config::from_string("data: {horizon_s: {human: 1.0, robot: 1.5}, chunk_k: 4}", "c.yaml");
  auto specs = chunk_specs_for(config, {"robot"});
  ASSERT_EQ(specs.size(), 1u);
  EXPECT_DOUBLE_EQ(specs.at("robot").horizon_s, 1.5);
  config.apply_override("data.embodiments=[robot, human]");
  specs = chunk_specs_for(config, {"robot"});
  EXPECT_EQ(specs.size(), 2u);
  EXPECT_EQ(specs.at("human").k, 4);
  config.apply_override("data.stats.q_low=0.5");
  config.apply_override("data.stats.q_high=0.2");
  EXPECT_THROW(StatsOptions::from_config(config), Error);
}

TEST(Stats, DatasetFolderWritesStatsJson) {
  const std::string dir = ::testing::TempDir() + "/egowam_stats_dataset";
  SyntheticOptions synthetic;
  synthetic.length = 40;
  synthetic.height = synthetic.width = 8;
  synthetic.wrist_cameras = false;
  write_synthetic_dataset(dir, 2, 2, 5, synthetic, /*overwrite=*/true);
  Config config = Config::from_string("data: {horizon_s: {human: 1.0, robot: 1.5}, chunk_k: 5}", "c.yaml");
  const NormalizerStats stats = run_stats(dir, config);
  const NormalizerStats loaded = NormalizerStats::load(dir + "/stats.json");
  EXPECT_TRUE(fs::exists(dir + "/stats.config.yaml"));
  for (const char* embodiment : {"robot", "human"}) {
    for (const char* quantity : {"action", "proprio"}) {
      EXPECT_EQ(loaded.at(embodiment, quantity).q01, stats.at(embodiment, quantity).q01);
      EXPECT_EQ(loaded.at(embodiment, quantity).q99, stats.at(embodiment, quantity).q99);
      EXPECT_EQ(loaded.at(embodiment, quantity).dims(), 14);
    }
  }
  // The same numbers as computing over the episodes in memory.
  const io::Dataset dataset = io::Dataset::open(dir);
  std::vector<Episode> episodes;
  for (const auto& entry : dataset.episodes()) {
    io::ReadOptions read;
    read.images = false;
    episodes.push_back(io::read_episode(entry.path, read));
    episodes.back().meta.embodiment = entry.embodiment;
  }
  const NormalizerStats memory = compute_stats(make_sources(episodes), chunk_specs_for(config, {"robot", "human"}),
                                               StatsOptions{}, "mem");
  EXPECT_EQ(memory.at("human", "action").q99, stats.at("human", "action").q99);

  // A config naming an embodiment the dataset lacks.
  config.apply_override("data.embodiments=[robot, dog]");
  config.apply_override("data.horizon_s.dog=0.5");
  try {
    compute_dataset_stats(dataset, config);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(dir), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'dog'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace egowam::data
