// The human embodiment records what the robot records (DESIGN.md "Aligned action channel"):
// the grasp frame at grasp time relative to the cup, the commanded closure at first contact,
// and a tracked mask for its idle hand.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "egowam/geometry/grasp_frame.h"
#include "egowam/io/episode_store.h"
#include "egowam/sim/human.h"
#include "egowam/sim/recorder.h"
#include "sim/grasp_probe.h"

namespace egowam::sim {
namespace {

TEST(Human, GraspFrameSitsInFrontOfThePalm) {
  for (int hand : {0, 1}) {
    const Eigen::Matrix4d T = T_hand_grasp(hand);
    const double mirror = hand == 0 ? -1.0 : 1.0;
    // Approach = palm normal (hand z), closing axis = thumb -> fingers (hand x; mirrored on the
    // left hand), z = x × y.
    EXPECT_TRUE((T.block<3, 1>(0, 0).isApprox(Eigen::Vector3d::UnitZ()))) << hand;
    EXPECT_TRUE((T.block<3, 1>(0, 1).isApprox(mirror * Eigen::Vector3d::UnitX()))) << hand;
    EXPECT_TRUE((T.block<3, 1>(0, 2).isApprox(mirror * Eigen::Vector3d::UnitY()))) << hand;
    EXPECT_TRUE((T.block<3, 1>(0, 3).isApprox(Eigen::Vector3d(0, 0, geo::kHandGraspDepth_m)))) << hand;
  }
}

TEST(Human, CommandedGraspFrameIsWhereTheHandGoes) {
  EpisodeSpec spec;
  spec.embodiment = "human";
  spec.image_max = 16;
  Simulation sim(spec);
  Command c;
  const Eigen::Matrix4d T_world_grasp = make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.1, -0.3, 1.0));
  c.T_world_target = {make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.1, 0.3, 1.0)), T_world_grasp};
  c.grip = {0.0, 0.7};
  c.T_world_head = robot_head_pose();
  for (int f = 0; f < 15; ++f) {
    sim.apply(c);
    sim.advance();
  }
  const Eigen::Matrix4d ee = sim.ee_poses()[1];
  EXPECT_LT((ee.block<3, 1>(0, 3) - T_world_grasp.block<3, 1>(0, 3)).norm(), 3e-3);
  EXPECT_LT((ee.block<3, 3>(0, 0) - T_world_grasp.block<3, 3>(0, 0)).norm(), 0.03);
  // The palm is kHandGraspDepth_m behind the grasp origin, along the approach.
  const Eigen::Matrix4d palm = sim.human()->palm_pose(1);
  EXPECT_NEAR((palm.block<3, 1>(0, 3) - ee.block<3, 1>(0, 3)).dot(Eigen::Vector3d::UnitX()), -geo::kHandGraspDepth_m,
              3e-3);
  // The recorded gripper is the command, not the measured aperture.
  EXPECT_DOUBLE_EQ(sim.grippers()[1], 0.7);
  EXPECT_DOUBLE_EQ(sim.grippers()[0], 0.0);
}

// The full 20-seed comparison is tests/sim/human_alignment_test.cpp (slow).
TEST(Human, GraspFrameAtGraspTimeMatchesTheRobot) { testing::expect_grasps_match_the_robot(3, getenv("EGOWAM_REPORT") != nullptr); }

TEST(Human, IdleHandIsNotTrackedAndRoundTrips) {
  namespace stdfs = std::filesystem;
  RecordOptions o;
  o.images = false;
  EpisodeSpec spec;
  spec.embodiment = "human";
  spec.seed = 3;
  spec.image_max = 16;
  DemoResult human = record_demonstration(spec, o);
  const Episode& ep = human.episode;
  ASSERT_EQ(ep.tracked.size(), static_cast<size_t>(2 * ep.length()));
  for (int64_t t = 0; t < ep.length(); ++t) {
    EXPECT_EQ(ep.tracked[2 * t], 0) << t;      // cup-on-saucer never uses the left hand
    EXPECT_EQ(ep.tracked[2 * t + 1], 1) << t;  // the right hand carries the cup
  }
  // The robot's idle arm holds its ready pose: nothing is masked, no key written.
  spec.embodiment = "robot";
  EXPECT_TRUE(record_demonstration(spec, o).episode.tracked.empty());
  // Through HDF5 (a minimal ego stream: the store requires one).
  Episode copy = ep;
  CameraStream& cam = copy.cameras["ego"];
  cam.height = cam.width = 2;
  cam.rgb.assign(ep.length() * 2 * 2 * 3, 0);
  cam.T_world_cam.assign(ep.length(), Eigen::Matrix4d::Identity());
  cam.K << 2, 0, 1, 0, 2, 1, 0, 0, 1;
  const std::string path = (stdfs::temp_directory_path() / ("egowam_tracked_" + std::to_string(getpid()) + ".h5")).string();
  io::write_episode(path, copy);
  EXPECT_EQ(io::read_episode(path).tracked, ep.tracked);
  stdfs::remove(path);
}

// The steady style is the default episode of the same seed with the head kept on the task: the
// same scene, hand and gripper path, another camera path while carrying.
TEST(Human, SteadyStyleChangesOnlyTheHead) {
  RecordOptions o;
  o.tracks.num_points = 0;
  o.depth = false;
  o.image_size = 16;
  EpisodeSpec spec;
  spec.embodiment = "human";
  spec.scenes = "wild";
  spec.seed = 4;
  spec.image_max = 16;
  const DemoResult a = record_demonstration(spec, o);
  spec.style = "steady";
  const DemoResult b = record_demonstration(spec, o);
  EXPECT_TRUE(a.success);
  EXPECT_TRUE(b.success);
  const Episode &A = a.episode, &B = b.episode;
  ASSERT_EQ(A.length(), B.length());
  double hand = 0, head = 0;
  for (int64_t t = 0; t < A.length(); ++t) {
    hand = std::max(hand, (A.T_world_ee_right[t].block<3, 1>(0, 3) - B.T_world_ee_right[t].block<3, 1>(0, 3)).norm());
    const auto &ca = A.cameras.at("ego").T_world_cam[t], &cb = B.cameras.at("ego").T_world_cam[t];
    head = std::max(head, Eigen::AngleAxisd(Eigen::Matrix3d(ca.block<3, 3>(0, 0).transpose() * cb.block<3, 3>(0, 0))).angle());
  }
  EXPECT_LT(hand, 0.005);  // the hand follows the same commands (contacts may differ by a hair)
  EXPECT_GT(head, 0.1);    // the default wearer glances away (> ~6 degrees) where the steady one does not
  EXPECT_EQ(A.gripper, B.gripper);
  EXPECT_TRUE(A.cameras.at("ego").T_world_cam.front().isApprox(B.cameras.at("ego").T_world_cam.front(), 1e-9));
}

TEST(Human, BagGroceryUsesBothHands) {
  RecordOptions o;
  o.images = false;
  EpisodeSpec spec;
  spec.task = "bag-grocery";
  spec.embodiment = "human";
  spec.seed = 4;
  spec.image_max = 16;
  EXPECT_TRUE(record_demonstration(spec, o).episode.tracked.empty());  // both hands work: all tracked
}

}  // namespace
}  // namespace egowam::sim
