#include "egowam/sim/tasks/bag_grocery.h"

#include <gtest/gtest.h>

#include "egowam/sim/recorder.h"
#include "egowam/sim/simulation.h"

namespace egowam::sim {
namespace {

EpisodeSpec bag_spec(uint64_t seed, const std::string& embodiment = "robot") {
  EpisodeSpec spec;
  spec.task = "bag-grocery";
  spec.embodiment = embodiment;
  spec.seed = seed;
  spec.image_max = 16;
  return spec;
}

// Puts free body `name` at `pos`, upright and at rest.
void place(World& world, const std::string& name, const Eigen::Vector3d& pos) {
  const int joint = world.joint(name + "_free");
  double* q = world.data()->qpos + world.model()->jnt_qposadr[joint];
  for (int i = 0; i < 3; ++i) q[i] = pos[i];
  q[3] = 1;
  q[4] = q[5] = q[6] = 0;
  double* v = world.data()->qvel + world.model()->jnt_dofadr[joint];
  for (int i = 0; i < 6; ++i) v[i] = 0;
}

void set_lid(World& world, double opening) {
  world.data()->qpos[world.model()->jnt_qposadr[world.joint("bin_lid_slide")]] = opening;
}

TEST(BagGrocery, LayoutKeepsItemsApartAndOutsideTheBin) {
  for (uint64_t seed = 0; seed < 10; ++seed) {
    Simulation sim(bag_spec(seed));
    const auto& L = dynamic_cast<const BagGrocery&>(sim.task()).layout();
    for (int i = 0; i < 3; ++i) {
      const auto& a = L.items[i];
      EXPECT_GT(std::abs(a.pos.y() - L.bin.y()), L.inner_half.y() + L.wall_thickness + a.radius) << "seed " << seed;
      for (int j = i + 1; j < 3; ++j)  // jaws open to 9 cm plus pads: 8 cm between surfaces
        EXPECT_GT((a.pos - L.items[j].pos).head<2>().norm() - a.radius - L.items[j].radius, 0.04) << "seed " << seed;
    }
    for (const auto& slot : L.slots()) {
      EXPECT_LT(std::abs(slot.x() - L.bin.x()) + 0.026, L.inner_half.x());
      EXPECT_LT(std::abs(slot.y() - L.bin.y()) + 0.026, L.inner_half.y());
    }
  }
}

TEST(BagGrocery, StagesFollowTheLidAndTheItemsAtRestInTheBin) {
  Simulation sim(bag_spec(3));
  auto& task = dynamic_cast<BagGrocery&>(sim.task());
  World& world = sim.world();
  const auto& L = task.layout();
  world.forward();
  EXPECT_NEAR(task.lid_opening(world), 0.0, 1e-9);
  // Items dropped in through a closed lid do not count: the lid gates stage 1.
  set_lid(world, 0.0);
  const auto slots = L.slots();
  for (int j = 0; j < 3; ++j) place(world, "item" + std::to_string(j), slots[j] + Eigen::Vector3d(0, 0, L.items[j].half_height));
  world.forward();
  task.update(world);
  EXPECT_EQ(task.stage(), 0);
  EXPECT_FALSE(task.success(world));
  EXPECT_EQ(task.items_loaded(world), 3);
  // Open lid, two items in, one held high above the bin: stage 1 + 2.
  set_lid(world, L.lid_travel);
  place(world, "item2", slots[2] + Eigen::Vector3d(0, 0, 0.2));
  world.forward();
  task.update(world);
  EXPECT_EQ(task.stage(), 3);
  EXPECT_FALSE(task.success(world));
  // Third one in: success.
  place(world, "item2", slots[2] + Eigen::Vector3d(0, 0, L.items[2].half_height));
  world.forward();
  task.update(world);
  EXPECT_EQ(task.stage(), 4);
  EXPECT_TRUE(task.success(world));
  // An item outside the bin's footprint is not loaded.
  place(world, "item0", L.bin + Eigen::Vector3d(0, L.inner_half.y() + 0.05, L.items[0].half_height));
  world.forward();
  EXPECT_EQ(task.items_loaded(world), 2);
  EXPECT_FALSE(task.success(world));
}

// The lid moves only through contact: the robot's closed jaws push its knob (no welding).
TEST(BagGrocery, RobotDemonstrationPushesTheLidOpenAndLoadsAllThree) {
  RecordOptions o;
  o.images = false;
  o.tracks.num_points = 0;
  DemoResult r = record_demonstration(bag_spec(11), o);
  EXPECT_TRUE(r.success);
  EXPECT_EQ(r.stage, 4);
  EXPECT_DOUBLE_EQ(r.score, 1.0);
}

TEST(BagGrocery, UnknownStyleNamesTheKnownOnes) {
  EpisodeSpec spec = bag_spec(1);
  spec.style = "unaligned";  // a robot has no unaligned style
  RecordOptions o;
  o.images = false;
  o.tracks.num_points = 0;
  try {
    record_demonstration(spec, o);
    FAIL() << "expected an error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("known: default"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace egowam::sim
