#pragma once
// The world-head contract. Everything egowam knows about a head lives in the head's own file
// pair (include/egowam/model/world_heads/<head>.h, src/model/world_heads/<head>.cpp), which
// defines its WorldHeadEntry: its name, the target kind it trains on, how it reads and
// validates its options (model.world.<name>.*), how many query points the loader samples for
// it, how the report draws its samples, and its factory. The module itself (WorldHeadImpl,
// world_head.h) provides the loss, the sampler, a target's shape, a random target for tests
// and benches, and its forward FLOPs. src/model/world_heads/registry.cpp lists the entries,
// one line per head (docs/architecture.md: "Adding a world head").
//
// Torch-free (the module type is only forward-declared), so config validation, the loader's
// options and the study can ask about heads without LibTorch.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "egowam/core/attributes.h"

namespace egowam {
class Config;
}

namespace egowam::model {

struct ModelConfig;
struct WorldSpec;
class WorldHeadImpl;

/// A head's own options, read from model.world.<name>.* by its entry; each head derives its
/// struct from this and reads it back with world_head_options<T>().
struct WorldHeadOptions {
  virtual ~WorldHeadOptions() = default;
};

/// How the report draws a head's sample next to its target.
enum class WorldPicture {
  kNone,     ///< nothing to draw (behaviour cloning)
  kDecoded,  ///< decoded to RGB through the pixel VAE (targets.pixel.weights)
  kPca,      ///< feature tokens projected to RGB by PCA on the ego image's patch grid
  kFlow,     ///< arrows at the query points over the ego image
};

struct WorldHeadEntry {
  std::string name;    ///< model.world.head
  std::string label;   ///< short name for reports ("3D-Flow")
  /// The target kind it trains on (targets/target_kind.h: pixel | dino | flow3d); "" for none.
  std::string target;
  WorldPicture picture = WorldPicture::kNone;
  /// Reads and validates model.world.<name>.* given the shared world settings (width,
  /// heads, ...); errors name the config file, key and value. Null: no options.
  std::function<std::shared_ptr<const WorldHeadOptions>(const Config& config, const WorldSpec& world,
                                                        const std::string& source)>
      read_options;
  /// Query points per sample the loader draws for a point-query target kind (flow3d); 0 for
  /// dense targets.
  std::function<int64_t(const WorldSpec& world)> queries;
  /// The module (nullptr for `none`).
  std::function<std::shared_ptr<WorldHeadImpl>(const ModelConfig& config)> make;
};

/// Every head, in registry order.
const std::vector<WorldHeadEntry>& world_heads();
/// The entry named `name`; throws egowam::Error naming `source`, the key and the known heads.
EGOWAM_NO_DANGLING const WorldHeadEntry& world_head(const std::string& name,
                                                 const std::string& source = "model.world.head");
/// Names accepted by `model.world.head`, in registry order.
std::vector<std::string> world_head_names();

/// Builds the head named by `config.world.head` (nullptr for `none`).
std::shared_ptr<WorldHeadImpl> make_world_head(const ModelConfig& config);

}  // namespace egowam::model
