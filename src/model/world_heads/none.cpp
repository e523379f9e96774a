#include "egowam/model/world_heads/none.h"

namespace egowam::model {

WorldHeadEntry none_entry() {
  WorldHeadEntry e;
  e.name = "none";
  e.label = "BC";
  e.queries = [](const WorldSpec&) { return int64_t{0}; };
  e.make = [](const ModelConfig&) { return std::shared_ptr<WorldHeadImpl>(); };
  return e;
}

}  // namespace egowam::model
