#include "egowam/model/world_heads/registry.h"

#include "egowam/core/error.h"
#include "egowam/model/model_config.h"
#include "egowam/model/world_heads/dino_ddt.h"
#include "egowam/model/world_heads/flow2d.h"
#include "egowam/model/world_heads/flow3d.h"
#include "egowam/model/world_heads/none.h"
#include "egowam/model/world_heads/pixel_dit.h"

namespace egowam::model {

const std::vector<WorldHeadEntry>& world_heads() {
  // One line per head; each entry is defined in its head's own .cpp.
  static const std::vector<WorldHeadEntry> heads = {
      none_entry(),
      pixel_dit_entry(),
      dino_ddt_entry(),
      flow3d_entry(),
      flow2d_entry(),
  };
  return heads;
}

const WorldHeadEntry& world_head(const std::string& name, const std::string& source) {
  for (const auto& e : world_heads())
    if (e.name == name) return e;
  std::string known;
  for (const auto& n : world_head_names()) known += (known.empty() ? "" : ", ") + n;
  fail(source, " = '", name, "' is not a world head (known: ", known, ")");
}

std::vector<std::string> world_head_names() {
  std::vector<std::string> names;
  for (const auto& e : world_heads()) names.push_back(e.name);
  return names;
}

std::shared_ptr<WorldHeadImpl> make_world_head(const ModelConfig& config) {
  return world_head(config.world.head, config.source + ": config key 'model.world.head'").make(config);
}

}  // namespace egowam::model
