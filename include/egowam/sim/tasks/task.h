#pragma once
// A manipulation task: the objects it adds to a scene, its sub-task stages (paper Sec. 5's
// normalised score) and its success predicate, all evaluated from simulator state.
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "egowam/sim/scene.h"
#include "egowam/sim/world.h"

namespace egowam::sim {

class Demonstrator;

class Task {
 public:
  virtual ~Task() = default;
  virtual std::string name() const = 0;
  /// Adds the task's objects at randomised poses to `scene`. `novel_objects`: the object
  /// variants held out for the ood split; `wild`: the wider in-the-wild object variety.
  virtual void populate(SceneSpec& scene, bool novel_objects, std::mt19937_64& rng) = 0;
  /// Names of the stages, in order; the last one is the task's success.
  virtual std::vector<std::string> stage_names() const = 0;
  /// Latches the stages reached so far from the current state (call once per control step).
  virtual void update(const World& world) = 0;
  /// Number of stages reached (0..stage_names().size()).
  int stage() const { return stage_; }
  /// stage() / number of stages.
  double score() const { return static_cast<double>(stage_) / stage_names().size(); }
  /// Whether the task is complete in the current state.
  virtual bool success(const World& world) const = 0;
  /// Evaluation episodes' default time limit: about twice the robot demonstrator's duration.
  virtual double time_limit_s() const = 0;
  /// The task's scripted demonstrator for `embodiment` (robot | human) and `style` over the
  /// layout populate() drew (sim/demonstrators/).
  virtual std::unique_ptr<Demonstrator> demonstrator(const std::string& embodiment, const std::string& style,
                                                     std::mt19937_64& rng) const = 0;

 protected:
  int stage_ = 0;
};

/// Tasks by name: "cup-on-saucer", "bag-grocery". Throws egowam::Error listing the names otherwise.
std::unique_ptr<Task> make_task(const std::string& name);
std::vector<std::string> task_names();

/// Whether the robot's jaws or arm links, or the human's hands, touch `body`.
bool touched(const World& world, int body);

}  // namespace egowam::sim
