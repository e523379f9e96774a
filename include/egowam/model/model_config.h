#pragma once
// Model hyper-parameters read from the `model.*` keys of an egowam::Config (presets in
// configs/model/). Plain structs without torch, so the CLI and benches can read them cheaply.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/model/world_heads/registry.h"

namespace egowam::model {

/// One embodiment's inputs: which stems it gets.
struct EmbodimentSpec {
  std::string name;          // "robot", "human", ...
  int64_t proprio_dim = 14;  // length of the normalised proprioception vector
  int64_t wrist_cameras = 0; // 0 or 2 (left, right); > 0 builds a wrist-vision stem
  /// Weight of this embodiment's action loss in the sum over embodiments (the paper sums them
  /// unweighted: 1); its world loss is not weighted.
  double action_loss_weight = 1.0;
};

/// Vision stem: ResNet-18 layout with GroupNorm, tokenised by learned queries.
struct VisionSpec {
  int64_t base_width = 16;  // channels of the first stage (ResNet-18: 64)
  int64_t tokens = 16;      // learned queries per image
  int64_t groups = 8;       // GroupNorm groups
  int64_t heads = 4;        // heads of the query cross-attention
  bool max_pool = true;     // ResNet's max-pool after the stem conv (false: 2x finer feature map)
  int64_t last_stride = 2;  // of the last stage (1: with max_pool, the finer map at a quarter of the stages' cost)
  // Ego-camera backbone: "resnet", or "dino" (a DINOv2 ViT from dino_weights, HF-named
  // safetensors; a relative path is tried against the config file's folder first, so a
  // checkpoint's own copy is found). Wrist stems are always ResNets.
  std::string ego_encoder = "resnet";
  std::string dino_weights;
  int64_t dino_heads = 6;
  bool freeze = true;       // dino: keep the ViT frozen
};

struct ProprioSpec {
  int64_t tokens = 2;
  int64_t hidden = 128;
};

struct TrunkSpec {
  int64_t width = 128;
  int64_t depth = 4;
  int64_t heads = 4;
  double mlp_ratio = 4.0;
  double dropout = 0.0;
  double drop_path = 0.0;  // stochastic depth at the last block
};

struct ActionHeadSpec {
  int64_t width = 128;
  int64_t depth = 2;   // (self-attention, cross-attention, MLP) blocks
  int64_t heads = 4;
  int64_t steps = 10;  // Euler steps at inference
  double tau_min = 0.001;
};

/// World head settings shared by every head; each head's own options (model.world.<head>.*)
/// are read and validated by its registry entry (world_heads/registry.h) into `options`.
struct WorldSpec {
  std::string head = "none";  // a name of world_head_names()
  double lambda = 1.0;
  /// Weight of the action loss in the total (model.action_weight): 0 trains the world head
  /// alone, the video-prediction pretraining of Pixel-PT.
  double action_weight = 1.0;
  std::string init_from;      // checkpoint folder whose world_head.* weights initialise the head (Pixel-PT)
  int64_t width = 128, depth = 2, heads = 4;
  double mlp_ratio = 4.0;
  int64_t steps = 10;         // sampler steps for visualisation
  std::shared_ptr<const WorldHeadOptions> options;  // the head's own (null for none)
};

/// Config checks shared by the model's settings and the heads' options: throw egowam::Error
/// naming the file, key and value.
void check_positive(const std::string& source, const std::string& key, int64_t value);
void check_divisible(const std::string& source, const std::string& width_key, int64_t width,
                     const std::string& heads_key, int64_t heads);

/// The head's options as its own type T; throws egowam::Error if the spec holds another head's.
template <typename T>
const T& world_head_options(const WorldSpec& world) {
  const T* options = dynamic_cast<const T*>(world.options.get());
  check(options != nullptr, "model.world: head '", world.head, "' has no options of the expected type");
  return *options;
}

/// How a co-training step weighs its samples (model.loss_weighting).
///   sample:     every sample counts equally whatever the batch split:
///               action = sum_e w_e sum_b l_eb / sum_e B_e (world: the same over valid samples).
///   embodiment: the paper's sum of per-embodiment means, action = sum_e w_e mean_b l_eb;
///               with 32 robot + 16 human samples a human sample weighs twice a robot one.
/// w_e = model.embodiments.<e>.action_loss_weight. One embodiment: the two are identical.
enum class LossWeighting { kSample, kEmbodiment };

struct ModelConfig {
  int64_t image_height = 64, image_width = 64;
  int64_t action_dim = 14;   // 14 (ypr) or 20 (rot6d)
  int64_t chunk_k = 16;      // data.chunk_k
  int64_t action_tokens = 16;
  int64_t future_tokens = 16;
  std::vector<EmbodimentSpec> embodiments;  // sorted by name; index = embodiment id
  VisionSpec vision;
  ProprioSpec proprio;
  TrunkSpec trunk;
  ActionHeadSpec action_head;
  WorldSpec world;
  LossWeighting loss_weighting = LossWeighting::kSample;  // model.loss_weighting: sample | embodiment
  std::string source = "<defaults>";  // config file, for messages

  /// Reads `model.*` (and `data.chunk_k`, `data.rotation`) and validates; throws
  /// egowam::Error naming the file, key and value on a bad setting.
  static ModelConfig from_config(const Config& config);
  /// Throws egowam::Error on inconsistent settings (width not divisible by heads, ...).
  void validate() const;
  /// Index of an embodiment; throws naming the embodiments that have stems.
  int64_t embodiment_index(const std::string& name) const;
  const EmbodimentSpec& embodiment(const std::string& name) const;
  /// Future tokens the trunk carries: `future_tokens` with a world head, 0 without one (a BC
  /// model has nothing to read them; they would only cost trunk compute).
  int64_t trunk_future_tokens() const { return world.head == "none" ? 0 : future_tokens; }
};

}  // namespace egowam::model
