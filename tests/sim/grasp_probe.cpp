#include "sim/grasp_probe.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "egowam/core/runtime.h"
#include "egowam/sim/simulation.h"
#include "egowam/sim/tasks/cup_on_saucer.h"

namespace egowam::sim::testing {

GraspProbe probe_grasp(const std::string& embodiment, const std::string& style, uint64_t seed,
                       const std::string& scenes) {
  EpisodeSpec spec;
  spec.embodiment = embodiment;
  spec.style = style;
  spec.scenes = scenes;
  spec.seed = seed;
  spec.image_max = 16;
  const double fps = 30.0;
  Simulation sim(spec, fps);
  // The recorder's demonstrator stream (recorder.cpp).
  std::mt19937_64 demo_rng(derive_seed(spec.seed, "sim/demo/" + spec.embodiment + "/" + spec.style));
  auto demo = make_demonstrator(sim.task(), spec.embodiment, spec.style, demo_rng);
  const auto& layout = dynamic_cast<const CupOnSaucer&>(sim.task()).layout();
  const int cup = sim.world().body("cup");
  GraspProbe probe;
  const int frames = static_cast<int>(std::ceil((demo->duration_s() + 0.6) * fps));
  for (int f = 0; f < frames; ++f) {
    sim.apply(demo->command(f / fps));
    // What record_frame would record now.
    const double grip = sim.grippers()[1];
    if (probe.grip_at_contact < 0 && touched(sim.world(), cup)) probe.grip_at_contact = grip;
    if (!probe.grasped && grip >= 1.0) {
      const Eigen::Matrix4d ee = sim.ee_poses()[1];
      const Eigen::Matrix4d T_cup = sim.world().body_pose(cup);
      const Eigen::Vector3d base = T_cup.block<3, 1>(0, 3) - layout.cup_half_height * T_cup.block<3, 1>(0, 2);
      probe.p_cup_ee = ee.block<3, 1>(0, 3) - base;
      probe.R_world_ee = ee.block<3, 3>(0, 0);
      probe.grasped = true;
    }
    if (f + 1 < frames) sim.advance();
  }
  sim.world().forward();
  probe.success = sim.task().success(sim.world()) &&
                  sim.task().stage() == static_cast<int>(sim.task().stage_names().size());
  return probe;
}

Summary summarise(const std::vector<double>& values) {
  Summary s;
  if (values.empty()) return s;
  for (double v : values) s.mean += v;
  s.mean /= values.size();
  for (double v : values) s.sd += (v - s.mean) * (v - s.mean);
  s.sd = values.size() > 1 ? std::sqrt(s.sd / (values.size() - 1)) : 0.0;
  s.max = *std::max_element(values.begin(), values.end());
  for (double v : values) s.max_abs = std::max(s.max_abs, std::abs(v));
  return s;
}

// Grasp-frame agreement between the embodiments: robot and human (both styles) episodes with
// the same seeds (same lab scene and cup), at the end of closing.
void expect_grasps_match_the_robot(int episodes, bool report) {
  std::vector<GraspProbe> robots;
  for (int i = 0; i < episodes; ++i) robots.push_back(probe_grasp("robot", "default", 700 + i));
  for (const char* style : {"default", "unaligned"}) {
    std::vector<double> d_mm, d_deg, grip_gap;
    for (int i = 0; i < episodes; ++i) {
      const uint64_t seed = 700 + i;
      const GraspProbe& robot = robots[i];
      const GraspProbe human = probe_grasp("human", style, seed);
      ASSERT_TRUE(robot.grasped && human.grasped) << style << " seed " << seed;
      EXPECT_TRUE(robot.success) << "robot seed " << seed;
      EXPECT_TRUE(human.success) << style << " seed " << seed;
      const double mm = 1e3 * (human.p_cup_ee - robot.p_cup_ee).norm();
      const double deg = Eigen::AngleAxisd(robot.R_world_ee.transpose() * human.R_world_ee).angle() * 180 / M_PI;
      EXPECT_LT(mm, 5.0) << style << " seed " << seed;
      EXPECT_LT(deg, 5.0) << style << " seed " << seed;
      d_mm.push_back(mm);
      d_deg.push_back(deg);
      // Gripper at first cup contact, both the commanded closure.
      ASSERT_GE(robot.grip_at_contact, 0) << "robot seed " << seed;
      ASSERT_GE(human.grip_at_contact, 0) << style << " seed " << seed;
      grip_gap.push_back(human.grip_at_contact - robot.grip_at_contact);
      if (report)
        std::printf("%s seed %llu: %.2f mm %.2f deg (cup base -> EE robot %.4f %.4f %.4f, human %.4f %.4f %.4f); "
                    "grip at contact robot %.3f human %.3f\n",
                    style, static_cast<unsigned long long>(seed), mm, deg, robot.p_cup_ee.x(), robot.p_cup_ee.y(),
                    robot.p_cup_ee.z(), human.p_cup_ee.x(), human.p_cup_ee.y(), human.p_cup_ee.z(),
                    robot.grip_at_contact, human.grip_at_contact);
    }
    const Summary mm = summarise(d_mm), deg = summarise(d_deg), gap = summarise(grip_gap);
    std::printf("human/%s vs robot over %d seeds: position %.2f +- %.2f mm (max %.2f), rotation %.2f +- %.2f deg "
                "(max %.2f); grip at first contact human - robot %.3f +- %.3f (max |.| %.3f)\n",
                style, episodes, mm.mean, mm.sd, mm.max, deg.mean, deg.sd, deg.max, gap.mean, gap.sd, gap.max_abs);
    EXPECT_LT(std::abs(gap.mean), 0.25) << style;
    EXPECT_LT(gap.max_abs, 0.35) << style;
  }
}

}  // namespace egowam::sim::testing
