#include "egowam/sim/tasks/cup_on_saucer.h"

#include <cmath>

#include "egowam/core/error.h"
#include "egowam/sim/demonstrators/demonstrator.h"
#include "sim/demonstrators/demo_common.h"

namespace egowam::sim {
namespace {

// Seen cup colours (lab) and held-out ones (ood objects).
const Eigen::Vector4d kSeenCups[] = {{0.85, 0.15, 0.12, 1}, {0.92, 0.9, 0.85, 1}, {0.95, 0.75, 0.1, 1}};
const Eigen::Vector4d kNovelCups[] = {{0.1, 0.35, 0.85, 1}, {0.15, 0.7, 0.3, 1}, {0.55, 0.2, 0.7, 1}};

}  // namespace

void CupOnSaucer::populate(SceneSpec& scene, bool novel_objects, std::mt19937_64& rng) {
  CupOnSaucerLayout& L = layout_;
  L.table_height = scene.table_height;
  Eigen::Vector4d cup_rgba;
  const int pick = std::uniform_int_distribution<int>(0, 2)(rng);
  if (novel_objects) {
    // Unseen cups: other colours, slimmer or wider, taller or shorter.
    cup_rgba = kNovelCups[pick];
    L.cup_radius = uniform(rng, 0, 1) < 0.5 ? uniform(rng, 0.025, 0.027) : uniform(rng, 0.033, 0.035);
    L.cup_half_height = uniform(rng, 0.035, 0.05);
  } else if (scene.name == "wild") {
    cup_rgba = Eigen::Vector4d(uniform(rng, 0.2, 1), uniform(rng, 0.1, 1), uniform(rng, 0.1, 1), 1);
    L.cup_radius = uniform(rng, 0.028, 0.032);
    L.cup_half_height = uniform(rng, 0.04, 0.048);
  } else {
    cup_rgba = kSeenCups[pick];
    L.cup_radius = 0.03;
    L.cup_half_height = 0.045;
  }
  // Cup on the right of the workspace, saucer on the left, never overlapping; the ranges
  // shrink about their centres with scene.placement.
  auto place = [&](double lo, double hi) { return 0.5 * (lo + hi) + scene.placement * (uniform(rng, lo, hi) - 0.5 * (lo + hi)); };
  L.cup = Eigen::Vector3d(place(0.30, 0.38), place(-0.20, -0.10), L.table_height + L.cup_half_height);
  L.saucer = Eigen::Vector3d(place(0.30, 0.38), place(0.0, 0.08), L.table_height + L.saucer_half_height);
  ObjectSpec cup;
  cup.name = "cup";
  cup.shape = "cylinder";
  cup.size = Eigen::Vector3d(L.cup_radius, L.cup_half_height, 0);
  cup.rgba = cup_rgba;
  cup.pos = L.cup;
  cup.yaw = scene.placement * uniform(rng, -3.14, 3.14);
  cup.mass = 0.08;
  ObjectSpec saucer;
  saucer.name = "saucer";
  saucer.shape = "cylinder";
  saucer.size = Eigen::Vector3d(L.saucer_radius, L.saucer_half_height, 0);
  saucer.rgba = scene.name == "wild" ? Eigen::Vector4d(uniform(rng, 0.5, 1), uniform(rng, 0.5, 1), uniform(rng, 0.5, 1), 1)
                                     : Eigen::Vector4d(0.95, 0.95, 0.97, 1);
  saucer.pos = L.saucer;
  saucer.mass = 0.2;
  scene.objects.push_back(cup);
  scene.objects.push_back(saucer);
}

void CupOnSaucer::update(const World& world) {
  const Eigen::Matrix4d cup = world.body_pose(world.body("cup"));
  const Eigen::Matrix4d saucer = world.body_pose(world.body("saucer"));
  const double bottom = cup(2, 3) - layout_.cup_half_height;
  const double xy_to_saucer = (cup.block<2, 1>(0, 3) - saucer.block<2, 1>(0, 3)).norm();
  // Lifted counts only while the cup is held: a cup knocked into the air is not a grasp.
  const bool lifted = touched(world, world.body("cup")) && bottom > layout_.table_height + 0.02;
  if (stage_ == 0 && lifted) stage_ = 1;
  if (stage_ == 1 && lifted && xy_to_saucer < 0.04) stage_ = 2;
  if (stage_ == 2 && success(world)) stage_ = 3;
}

bool CupOnSaucer::success(const World& world) const {
  const int cup_body = world.body("cup");
  const Eigen::Matrix4d cup = world.body_pose(cup_body);
  const Eigen::Matrix4d saucer = world.body_pose(world.body("saucer"));
  const double xy = (cup.block<2, 1>(0, 3) - saucer.block<2, 1>(0, 3)).norm();
  const double bottom = cup(2, 3) - layout_.cup_half_height;
  const double saucer_top = saucer(2, 3) + layout_.saucer_half_height;
  const bool upright = cup(2, 2) > std::cos(15.0 * M_PI / 180.0);
  const bool on_saucer = xy < layout_.saucer_radius - 0.02 && std::abs(bottom - saucer_top) < 0.01;
  // Released: neither jaws nor fingers touch the cup.
  const bool released = !touched(world, cup_body);
  return upright && on_saucer && released;
}

std::unique_ptr<Demonstrator> CupOnSaucer::demonstrator(const std::string& embodiment, const std::string& style,
                                                std::mt19937_64& rng) const {
  return demo::make_cup_on_saucer_demo(layout(), embodiment, style, rng);
}

}  // namespace egowam::sim
