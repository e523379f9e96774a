#include "egowam/sim/tasks/bag_grocery.h"

#include <cmath>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/sim/demonstrators/demonstrator.h"
#include "sim/demonstrators/demo_common.h"

namespace egowam::sim {
namespace {

// Seen item colours (lab: a red, a yellow and a green can) and held-out ones (ood objects).
const Eigen::Vector4d kSeenItems[] = {{0.8, 0.12, 0.1, 1}, {0.95, 0.8, 0.15, 1}, {0.2, 0.6, 0.25, 1}};
const Eigen::Vector4d kNovelItems[] = {{0.15, 0.3, 0.85, 1}, {0.6, 0.25, 0.75, 1}, {0.95, 0.55, 0.75, 1}};

std::string vec(double a, double b, double c) {
  std::ostringstream out;
  out << a << " " << b << " " << c;
  return out.str();
}

// Bit 8 for the walls and 4 for the lid keep the sliding lid from rubbing on the walls it
// rests on; both still meet items (type 1) and jaws and hands (type 2).
std::string bin_mjcf(const BagGroceryLayout& L, const Eigen::Vector4d& rgba) {
  const double ix = L.inner_half.x(), iy = L.inner_half.y(), wt = L.wall_thickness, wh = L.wall_height;
  std::ostringstream x;
  const std::string colour = vec(rgba[0], rgba[1], rgba[2]) + " 1";
  auto wall = [&](const std::string& name, double px, double py, double sx, double sy) {
    x << " <geom name='bin_" << name << "' type='box' pos='" << vec(px, py, wh / 2) << "' size='"
      << vec(sx, sy, wh / 2) << "' rgba='" << colour << "' contype='8' conaffinity='3'/>\n";
  };
  x << "<body name='bin' pos='" << vec(L.bin.x(), L.bin.y(), L.bin.z()) << "'>\n";
  wall("near", -(ix + wt / 2), 0, wt / 2, iy + wt);
  wall("far", ix + wt / 2, 0, wt / 2, iy + wt);
  wall("right", 0, -(iy + wt / 2), ix, wt / 2);
  wall("left", 0, iy + wt / 2, ix, wt / 2);
  x << " <body name='bin_lid' pos='" << vec(0, 0, wh + L.lid_thickness / 2) << "'>\n"
    << "  <joint name='bin_lid_slide' type='slide' axis='1 0 0' range='0 " << L.lid_travel + 0.01
    << "' damping='3' armature='0.05'/>\n"
    << "  <geom name='bin_lid' type='box' size='" << vec(ix + wt, iy + wt, L.lid_thickness / 2)
    << "' mass='0.15' rgba='" << vec(0.9 * rgba[0], 0.9 * rgba[1], 0.9 * rgba[2]) << " 1' contype='4' conaffinity='3'/>\n"
    << "  <geom name='bin_knob' type='box' pos='"
    << vec(-(ix + wt) + L.knob_half_x, 0, L.lid_thickness / 2 + L.knob_half_height) << "' size='"
    << vec(L.knob_half_x, 0.03, L.knob_half_height) << "' mass='0.02' rgba='0.2 0.2 0.22 1' contype='4' conaffinity='3'/>\n"
    << " </body>\n</body>\n";
  return x.str();
}

}  // namespace

std::array<Eigen::Vector3d, 3> BagGroceryLayout::slots() const {
  std::array<Eigen::Vector3d, 3> out;
  for (int i = 0; i < 3; ++i) out[i] = bin + Eigen::Vector3d(0.075 * (i - 1), 0, 0);
  return out;
}

Eigen::Vector3d BagGroceryLayout::knob_face() const {
  return bin + Eigen::Vector3d(-(inner_half.x() + wall_thickness), 0, wall_height + lid_thickness + knob_half_height);
}

void BagGrocery::populate(SceneSpec& scene, bool novel_objects, std::mt19937_64& rng) {
  BagGroceryLayout& L = layout_;
  L.table_height = scene.table_height;
  auto place = [&](double lo, double hi) { return 0.5 * (lo + hi) + scene.placement * (uniform(rng, lo, hi) - 0.5 * (lo + hi)); };
  L.bin = Eigen::Vector3d(place(0.33, 0.35), place(0.09, 0.10), L.table_height);
  const bool wild = scene.name == "wild";
  const Eigen::Vector4d bin_rgba = wild ? Eigen::Vector4d(uniform(rng, 0.3, 0.9), uniform(rng, 0.3, 0.9), uniform(rng, 0.3, 0.9), 1)
                                        : Eigen::Vector4d(0.55, 0.4, 0.25, 1);
  for (int j = 0; j < 3; ++j) {
    GroceryItem& item = L.items[j];
    Eigen::Vector4d rgba = kSeenItems[j];
    if (novel_objects) {
      // Unseen items: other colours, thinner or thicker cans, and boxes.
      rgba = kNovelItems[std::uniform_int_distribution<int>(0, 2)(rng)];
      item.radius = uniform(rng, 0, 1) < 0.5 ? uniform(rng, 0.018, 0.019) : uniform(rng, 0.025, 0.026);
      item.half_height = uniform(rng, 0.035, 0.042);
      item.box = uniform(rng, 0, 1) < 0.5;
    } else if (wild) {
      rgba = Eigen::Vector4d(uniform(rng, 0.1, 1), uniform(rng, 0.1, 1), uniform(rng, 0.1, 1), 1);
      item.radius = uniform(rng, 0.022, 0.026);
      item.half_height = uniform(rng, 0.035, 0.042);
      item.box = uniform(rng, 0, 1) < 0.4;
    }
    // A row along y, the most negative first in the demonstrators' picking order.
    item.pos = Eigen::Vector3d(place(0.30, 0.37), -0.04 - 0.095 * j + place(-0.008, 0.008),
                               L.table_height + item.half_height);
    ObjectSpec o;
    o.name = "item" + std::to_string(j);
    o.shape = item.box ? "box" : "cylinder";
    o.size = item.box ? Eigen::Vector3d(item.radius, item.radius, item.half_height)
                      : Eigen::Vector3d(item.radius, item.half_height, 0);
    o.rgba = rgba;
    o.pos = item.pos;
    o.yaw = item.box ? scene.placement * uniform(rng, -0.25, 0.25) : 0.0;
    o.mass = 0.1;
    o.solref = 0.01;  // softer contacts: items resting against each other stay calm
    scene.objects.push_back(o);
  }
  scene.task_mjcf += bin_mjcf(L, bin_rgba);
}

double BagGrocery::lid_opening(const World& world) const {
  return world.data()->qpos[world.model()->jnt_qposadr[world.joint("bin_lid_slide")]];
}

int BagGrocery::items_loaded(const World& world) const {
  const BagGroceryLayout& L = layout_;
  int loaded = 0;
  for (int j = 0; j < 3; ++j) {
    const int body = world.body("item" + std::to_string(j));
    const Eigen::Vector3d p = world.body_pose(body).block<3, 1>(0, 3);
    const bool inside = std::abs(p.x() - L.bin.x()) < L.inner_half.x() && std::abs(p.y() - L.bin.y()) < L.inner_half.y();
    const bool down = p.z() < L.bin.z() + L.wall_height + L.items[j].half_height;
    if (inside && down && !touched(world, body)) ++loaded;
  }
  return loaded;
}

void BagGrocery::update(const World& world) {
  if (stage_ == 0 && lid_opening(world) >= layout_.opened_at) stage_ = 1;
  if (stage_ >= 1) stage_ = std::max(stage_, 1 + items_loaded(world));
}

bool BagGrocery::success(const World& world) const {
  return lid_opening(world) >= layout_.opened_at && items_loaded(world) == 3;
}

std::unique_ptr<Demonstrator> BagGrocery::demonstrator(const std::string& embodiment, const std::string& style,
                                                std::mt19937_64& rng) const {
  return demo::make_bag_grocery_demo(layout(), embodiment, style, rng);
}

}  // namespace egowam::sim
