#pragma once
// bag-grocery: open a container and load three items from randomised positions. The
// container is a low bin fixed on the table under a lid that slides away (+x) when its knob
// is pushed; the items (cans, and boxes in the wild and ood variants) stand in a row on the
// right. Stages: opened (lid slid past opened_at), then one stage per item resting in the
// bin; success is all three in, released, with the lid open.
#include <Eigen/Core>

#include <array>

#include "egowam/sim/tasks/task.h"

namespace egowam::sim {

struct GroceryItem {
  Eigen::Vector3d pos{0, 0, 0};  // centre at rest
  double radius = 0.022;         // cylinder radius, or box half-width (x and y)
  double half_height = 0.035;
  bool box = false;
};

/// Where populate() put the container and items (read by the scripted demonstrators).
struct BagGroceryLayout {
  double table_height = 0.75;
  Eigen::Vector3d bin{0, 0, 0};        // centre of the bin's floor (on the table top)
  Eigen::Vector2d inner_half{0.11, 0.045};  // inner half extents along x and y
  double wall_height = 0.05, wall_thickness = 0.008;
  double lid_thickness = 0.01, knob_half_x = 0.01, knob_half_height = 0.02;
  double lid_travel = 0.24;            // full slide of the lid (m)
  double opened_at = 0.20;             // slide past which the bin counts as open
  std::array<GroceryItem, 3> items;
  /// Drop spots inside the bin, near to far along x.
  std::array<Eigen::Vector3d, 3> slots() const;
  /// The knob's near (-x) face centre with the lid closed.
  Eigen::Vector3d knob_face() const;
};

class BagGrocery : public Task {
 public:
  std::string name() const override { return "bag-grocery"; }
  void populate(SceneSpec& scene, bool novel_objects, std::mt19937_64& rng) override;
  std::vector<std::string> stage_names() const override { return {"opened", "one-loaded", "two-loaded", "three-loaded"}; }
  double time_limit_s() const override { return 30.0; }  // robot demos run ~15 s
  std::unique_ptr<Demonstrator> demonstrator(const std::string& embodiment, const std::string& style,
                                             std::mt19937_64& rng) const override;
  void update(const World& world) override;
  bool success(const World& world) const override;
  const BagGroceryLayout& layout() const { return layout_; }
  /// How far the lid has slid open (m).
  double lid_opening(const World& world) const;
  /// Items at rest inside the bin and touched by neither jaws nor fingers.
  int items_loaded(const World& world) const;

 private:
  BagGroceryLayout layout_;
};

}  // namespace egowam::sim
