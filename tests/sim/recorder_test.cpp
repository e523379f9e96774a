#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <functional>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/dataset.h"
#include "egowam/io/episode_store.h"
#include "egowam/sim/collect.h"
#include "egowam/sim/recorder.h"

namespace egowam::sim {
namespace {

RecordOptions small_options() {
  RecordOptions o;
  o.image_size = 24;
  o.tracks.num_points = 16;
  return o;
}

EpisodeSpec robot_spec(uint64_t seed) {
  EpisodeSpec spec;
  spec.seed = seed;
  spec.image_max = 64;
  return spec;
}

TEST(Recorder, SameSeedGivesByteIdenticalEpisode) {
  const DemoResult a = record_demonstration(robot_spec(21), small_options());
  const DemoResult b = record_demonstration(robot_spec(21), small_options());
  ASSERT_GT(a.episode.length(), 100);
  ASSERT_EQ(a.episode.length(), b.episode.length());
  for (const char* cam : {"ego", "wrist_left", "wrist_right"}) {
    ASSERT_TRUE(a.episode.cameras.count(cam)) << cam;
    EXPECT_EQ(a.episode.cameras.at(cam).rgb, b.episode.cameras.at(cam).rgb) << cam;
  }
  EXPECT_EQ(a.episode.joints_q, b.episode.joints_q);
  EXPECT_EQ(a.episode.tracks->xyz_world, b.episode.tracks->xyz_world);
  // A different seed is a different episode.
  const DemoResult c = record_demonstration(robot_spec(22), small_options());
  EXPECT_NE(a.episode.cameras.at("ego").rgb, c.episode.cameras.at("ego").rgb);
}

TEST(Recorder, RobotEpisodeLayoutAndFkOfRecordedJoints) {
  const DemoResult r = record_demonstration(robot_spec(5), small_options());
  const Episode& ep = r.episode;
  EXPECT_TRUE(r.success);
  EXPECT_EQ(ep.meta.success, 1);
  const size_t T = ep.length();
  EXPECT_EQ(ep.meta.embodiment, "robot");
  EXPECT_EQ(ep.num_joints, kRobotJoints);
  ASSERT_EQ(ep.joints_q.size(), T * kRobotJoints);
  ASSERT_EQ(ep.gripper.size(), T * 2);
  ASSERT_EQ(ep.T_world_ee_left.size(), T);
  EXPECT_EQ(ep.cameras.at("ego").rgb.size(), T * 24 * 24 * 3);
  EXPECT_EQ(ep.t_ns[1] - ep.t_ns[0], 33333333);
  // The robot's ego camera is static.
  EXPECT_LT((ep.cameras.at("ego").T_world_cam.front() - ep.cameras.at("ego").T_world_cam.back()).norm(), 1e-9);
  // EE poses are forward kinematics of the recorded joints (reference chain, both arms).
  auto base = [](double y) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T(1, 3) = y;
    T(2, 3) = kArmBaseZ;
    return T;
  };
  const Arx5Kinematics left(base(kArmBaseY)), right(base(-kArmBaseY));
  double gripper_max = 0;
  for (size_t t = 0; t < T; ++t) {
    const Eigen::Map<const Vector6d> q_left(&ep.joints_q[t * kRobotJoints]);
    const Eigen::Map<const Vector6d> q_right(&ep.joints_q[t * kRobotJoints + 6]);
    EXPECT_LT((left.fk(q_left) - ep.T_world_ee_left[t]).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((right.fk(q_right) - ep.T_world_ee_right[t]).cwiseAbs().maxCoeff(), 1e-9);
    gripper_max = std::max(gripper_max, static_cast<double>(ep.gripper[2 * t + 1]));
  }
  EXPECT_GT(gripper_max, 0.99);  // the right gripper closed on the cup
}

TEST(Recorder, HumanEpisodeHasMovingHeadAndNoWrists) {
  EpisodeSpec spec;
  spec.embodiment = "human";
  spec.scenes = "wild";
  spec.seed = 8;
  spec.image_max = 64;
  const DemoResult r = record_demonstration(spec, small_options());
  const Episode& ep = r.episode;
  EXPECT_TRUE(r.success);
  EXPECT_EQ(ep.cameras.count("wrist_left"), 0u);
  EXPECT_EQ(ep.num_joints, 0);
  const auto& cams = ep.cameras.at("ego").T_world_cam;
  double moved = 0;
  for (const auto& T : cams) moved = std::max(moved, (T.block<3, 1>(0, 3) - cams.front().block<3, 1>(0, 3)).norm());
  EXPECT_GT(moved, 0.01);
  // The grip readout closes while the hand holds the cup and opens again at the end.
  float grip_max = 0;
  for (size_t t = 0; t < static_cast<size_t>(ep.length()); ++t) grip_max = std::max(grip_max, ep.gripper[2 * t + 1]);
  EXPECT_GT(grip_max, 0.6f);
  EXPECT_LT(ep.gripper.back(), 0.3f);
}

// Collection with several workers writes the same dataset as with one: the same seeds, in the
// same order, byte-identical images and trajectories (each worker has its own simulator and
// GL context).
TEST(Collect, WorkerCountDoesNotChangeTheDataset) {
  namespace stdfs = std::filesystem;
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_collect_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  std::vector<std::vector<Episode>> runs;
  for (int workers : {1, 3}) {
    CollectOptions o;
    o.embodiment = "human";
    o.scenes = "wild";
    o.episodes = 5;
    o.seed = 40;
    o.workers = workers;
    o.out = dir + "/w" + std::to_string(workers);
    o.record = small_options();
    o.record.wrist = false;
    const CollectSummary summary = collect(o);
    EXPECT_EQ(summary.successes, 5);
    std::vector<Episode> episodes;
    const io::Dataset dataset = io::Dataset::open(o.out);
    for (const auto& e : dataset.episodes()) episodes.push_back(io::read_episode(e.path));
    runs.push_back(std::move(episodes));
  }
  ASSERT_EQ(runs[0].size(), 5u);
  ASSERT_EQ(runs[1].size(), 5u);
  for (size_t i = 0; i < runs[0].size(); ++i) {
    const Episode &a = runs[0][i], &b = runs[1][i];
    EXPECT_EQ(a.meta.seed, b.meta.seed) << "episode " << i;
    ASSERT_EQ(a.length(), b.length()) << "episode " << i;
    EXPECT_EQ(a.cameras.at("ego").rgb, b.cameras.at("ego").rgb) << "episode " << i;
    EXPECT_EQ(a.gripper, b.gripper) << "episode " << i;
    EXPECT_EQ(a.T_world_ee_right, b.T_world_ee_right) << "episode " << i;
    EXPECT_EQ(a.tracks->xyz_world, b.tracks->xyz_world) << "episode " << i;
  }
  EXPECT_NE(runs[0][0].cameras.at("ego").rgb, runs[0][1].cameras.at("ego").rgb);
  stdfs::remove_all(dir);
}

// An invalid option of an overwriting collection is an egowam error before anything is
// written, and the dataset already in --out stays as it was (it used to be deleted first).
TEST(Collect, InvalidOptionsLeaveTheExistingDatasetIntact) {
  namespace stdfs = std::filesystem;
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_collect_bad_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  data::SyntheticOptions tiny;
  tiny.length = 6;
  tiny.height = 16;
  tiny.width = 16;
  data::write_synthetic_dataset(dir, 2, 1, 3, tiny);
  const std::string manifest = fs::read_text(fs::join(dir, io::kManifestName));
  const std::vector<std::pair<std::string, std::function<void(CollectOptions&)>>> bad = {
      {"style", [](CollectOptions& o) { o.style = "weird"; }},
      {"scenes", [](CollectOptions& o) { o.scenes = "mars"; }},
      {"image size", [](CollectOptions& o) { o.record.image_size = 0; }},
      {"image size", [](CollectOptions& o) { o.record.image_size = 100000; }},
      {"query every", [](CollectOptions& o) { o.record.tracks.query_every = 0; }},
      {"track points", [](CollectOptions& o) { o.record.tracks.num_points = -5; }},
      {"task", [](CollectOptions& o) { o.task = "juggle"; }},
      {"workers", [](CollectOptions& o) { o.workers = -1; }},
  };
  for (const auto& [what, edit] : bad) {
    CollectOptions o;
    o.out = dir;
    o.overwrite = true;
    o.episodes = 2;
    o.workers = 1;
    o.record = small_options();
    edit(o);
    try {
      collect(o);
      ADD_FAILURE() << what << ": no error";
    } catch (const Error& e) {
      SCOPED_TRACE(e.what());
    } catch (const std::exception& e) {
      ADD_FAILURE() << what << ": not an egowam error: " << e.what();
    }
    ASSERT_TRUE(stdfs::exists(fs::join(dir, io::kManifestName))) << what << ": the old dataset was removed";
    EXPECT_EQ(fs::read_text(fs::join(dir, io::kManifestName)), manifest) << what;
    EXPECT_EQ(io::Dataset::open(dir).size(), 3) << what;
  }
  stdfs::remove_all(dir);
}

}  // namespace
}  // namespace egowam::sim
