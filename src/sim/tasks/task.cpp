#include "egowam/sim/tasks/task.h"

#include "egowam/core/error.h"
#include "egowam/sim/tasks/bag_grocery.h"
#include "egowam/sim/tasks/cup_on_saucer.h"

namespace egowam::sim {

namespace {

using TaskFactory = std::unique_ptr<Task> (*)();

template <typename T>
std::unique_ptr<Task> make() {
  return std::make_unique<T>();
}

// One line per task; its name is the one its class reports.
const std::vector<TaskFactory>& task_registry() {
  static const std::vector<TaskFactory> tasks = {
      make<CupOnSaucer>,
      make<BagGrocery>,
  };
  return tasks;
}

}  // namespace

std::unique_ptr<Task> make_task(const std::string& name) {
  for (const auto& factory : task_registry()) {
    auto task = factory();
    if (task->name() == name) return task;
  }
  std::string known;
  for (const auto& n : task_names()) known += (known.empty() ? "" : ", ") + n;
  fail("sim: unknown task '", name, "' (known: ", known, ")");
}

std::vector<std::string> task_names() {
  std::vector<std::string> names;
  for (const auto& factory : task_registry()) names.push_back(factory()->name());
  return names;
}

bool touched(const World& world, int body) {
  return world.in_contact(body, "left_") || world.in_contact(body, "right_") || world.in_contact(body, "hand_");
}

}  // namespace egowam::sim
