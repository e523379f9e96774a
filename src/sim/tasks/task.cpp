#include "egowam/sim/tasks/task.h"

#include "egowam/core/error.h"
#include "egowam/sim/tasks/bag_grocery.h"
#include "egowam/sim/tasks/cup_on_saucer.h"

namespace egowam::sim {

std::unique_ptr<Task> make_task(const std::string& name) {
  if (name == "cup-on-saucer") return std::make_unique<CupOnSaucer>();
  if (name == "bag-grocery") return std::make_unique<BagGrocery>();
  fail("sim: unknown task '", name, "' (known: cup-on-saucer, bag-grocery)");
}

std::vector<std::string> task_names() { return {"cup-on-saucer", "bag-grocery"}; }

bool touched(const World& world, int body) {
  return world.in_contact(body, "left_") || world.in_contact(body, "right_") || world.in_contact(body, "hand_");
}

}  // namespace egowam::sim
