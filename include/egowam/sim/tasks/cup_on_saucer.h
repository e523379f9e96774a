#pragma once
// cup-on-saucer: a cup at a randomised pose is placed upright on a saucer at a randomised
// position. Stages: grasped (lifted off the table while jaws or fingers touch it),
// over-saucer, placed (upright on the saucer and released).
#include <Eigen/Core>

#include "egowam/sim/tasks/task.h"

namespace egowam::sim {

/// Where populate() put the objects (read by the scripted demonstrators).
struct CupOnSaucerLayout {
  Eigen::Vector3d cup{0, 0, 0};     // cup centre at rest
  Eigen::Vector3d saucer{0, 0, 0};  // saucer centre at rest
  double cup_radius = 0.03, cup_half_height = 0.045;
  double saucer_radius = 0.07, saucer_half_height = 0.006;
  double table_height = 0.75;
};

class CupOnSaucer : public Task {
 public:
  std::string name() const override { return "cup-on-saucer"; }
  void populate(SceneSpec& scene, bool novel_objects, std::mt19937_64& rng) override;
  std::vector<std::string> stage_names() const override { return {"grasped", "over-saucer", "placed"}; }
  double time_limit_s() const override { return 15.0; }  // robot demos run ~7 s
  std::unique_ptr<Demonstrator> demonstrator(const std::string& embodiment, const std::string& style,
                                             std::mt19937_64& rng) const override;
  void update(const World& world) override;
  bool success(const World& world) const override;
  const CupOnSaucerLayout& layout() const { return layout_; }

 private:
  CupOnSaucerLayout layout_;
};

}  // namespace egowam::sim
