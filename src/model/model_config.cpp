#include "egowam/model/model_config.h"

#include <algorithm>
#include <filesystem>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/options.h"

#include "egowam/data/action_chunk.h"
#include "egowam/model/world_heads/registry.h"

namespace egowam::model {
namespace {

using options::Table;

const Table<ModelConfig>& model_table() {
  static const auto table =
      Table<ModelConfig>()
          .add("model.action_dim", &ModelConfig::action_dim,
               "values per action step (default: 14 with data.rotation ypr, 20 with rot6d)", options::positive())
          .add("model.action_tokens", &ModelConfig::action_tokens, "action query tokens of the trunk",
               options::positive())
          .add("model.future_tokens", &ModelConfig::future_tokens,
               "future tokens of the trunk (world-head models only)", options::positive())
          .registered();
  return table;
}

const Table<EmbodimentSpec>& embodiment_table() {
  static const auto table =
      Table<EmbodimentSpec>()
          .require("model.embodiments.*.proprio_dim", &EmbodimentSpec::proprio_dim,
                   "length of the embodiment's normalised proprioception vector", options::positive())
          .add("model.embodiments.*.wrist_cameras", &EmbodimentSpec::wrist_cameras,
               "wrist cameras (left, right); > 0 builds a wrist-vision stem", options::one_of_numbers({0, 2}))
          .add("model.embodiments.*.action_loss_weight", &EmbodimentSpec::action_loss_weight,
               "weight of the embodiment's action loss (0: its data trains the world head only)",
               options::at_least(0))
          .registered();
  return table;
}

const Table<VisionSpec>& vision_table() {
  static const auto table =
      Table<VisionSpec>()
          .add("model.vision.base_width", &VisionSpec::base_width, "channels of the ResNet's first stage (ResNet-18: 64)",
               options::positive())
          .add("model.vision.tokens", &VisionSpec::tokens, "learned query tokens per image", options::positive())
          .add("model.vision.groups", &VisionSpec::groups, "GroupNorm groups", options::positive())
          .add("model.vision.heads", &VisionSpec::heads, "heads of the query cross-attention", options::positive())
          .add("model.vision.max_pool", &VisionSpec::max_pool,
               "ResNet's max-pool after the stem convolution (false: a 2x finer feature map)")
          .add("model.vision.last_stride", &VisionSpec::last_stride,
               "stride of the last stage (1: with max_pool, the finer map at a quarter of the cost)",
               options::one_of_numbers({1, 2}))
          .add("model.vision.ego_encoder", &VisionSpec::ego_encoder,
               "ego-camera backbone (dino: a DINOv2 ViT from dino_weights); wrist stems are ResNets",
               options::one_of({"resnet", "dino"}))
          .add("model.vision.dino_weights", &VisionSpec::dino_weights,
               "HF-named DINOv2 safetensors (relative: tried beside the config file first)")
          .add("model.vision.dino_heads", &VisionSpec::dino_heads, "heads of the DINOv2 ViT", options::positive())
          .add("model.vision.freeze", &VisionSpec::freeze, "keep the DINOv2 ViT frozen")
          .registered();
  return table;
}

const Table<ProprioSpec>& proprio_table() {
  static const auto table =
      Table<ProprioSpec>()
          .add("model.proprio.tokens", &ProprioSpec::tokens, "tokens per proprioception vector", options::positive())
          .add("model.proprio.hidden", &ProprioSpec::hidden, "hidden width of the proprioception MLP",
               options::positive())
          .registered();
  return table;
}

const Table<TrunkSpec>& trunk_table() {
  static const auto table =
      Table<TrunkSpec>()
          .add("model.trunk.width", &TrunkSpec::width, "token width of the shared trunk", options::positive())
          .add("model.trunk.depth", &TrunkSpec::depth, "transformer blocks of the trunk", options::positive())
          .add("model.trunk.heads", &TrunkSpec::heads, "attention heads of the trunk", options::positive())
          .add("model.trunk.mlp_ratio", &TrunkSpec::mlp_ratio, "MLP width over token width", options::positive())
          .add("model.trunk.dropout", &TrunkSpec::dropout, "dropout of the trunk's blocks",
               options::in_half_open(0, 1))
          .add("model.trunk.drop_path", &TrunkSpec::drop_path, "stochastic depth at the last block",
               options::in_half_open(0, 1))
          .registered();
  return table;
}

const Table<ActionHeadSpec>& action_head_table() {
  static const auto table =
      Table<ActionHeadSpec>()
          .add("model.action_head.width", &ActionHeadSpec::width, "token width of the flow-matching action head",
               options::positive())
          .add("model.action_head.depth", &ActionHeadSpec::depth,
               "(self-attention, cross-attention, MLP) blocks of the action head", options::positive())
          .add("model.action_head.heads", &ActionHeadSpec::heads, "attention heads of the action head",
               options::positive())
          .add("model.action_head.steps", &ActionHeadSpec::steps, "Euler steps at inference", options::positive())
          .add("model.action_head.tau_min", &ActionHeadSpec::tau_min, "smallest flow time drawn in training",
               options::in_open(0, 1))
          .registered();
  return table;
}

const Table<WorldSpec>& world_table() {
  static const auto table =
      Table<WorldSpec>()
          .add("model.world.head", &WorldSpec::head, "world head: none, or a name of the world-head registry")
          .add("model.world.lambda", &WorldSpec::lambda, "weight of the world loss in the total", options::at_least(0))
          .add("model.action_weight", &WorldSpec::action_weight,
               "weight of the action loss in the total (0: the world head alone, Pixel-PT's pretraining)",
               options::at_least(0))
          .add("model.world.init_from", &WorldSpec::init_from,
               "checkpoint folder whose world_head.* weights start the head (Pixel-PT)")
          .add("model.world.width", &WorldSpec::width, "token width of the world head", options::positive())
          .add("model.world.depth", &WorldSpec::depth, "blocks of the world head", options::positive())
          .add("model.world.heads", &WorldSpec::heads, "attention heads of the world head", options::positive())
          .add("model.world.mlp_ratio", &WorldSpec::mlp_ratio, "MLP width over token width", options::positive())
          .add("model.world.steps", &WorldSpec::steps, "sampler steps of the world head's visualisation",
               options::positive())
          .registered();
  return table;
}

EGOWAM_OPTIONS(model_table);
EGOWAM_OPTIONS(embodiment_table);
EGOWAM_OPTIONS(vision_table);
EGOWAM_OPTIONS(proprio_table);
EGOWAM_OPTIONS(trunk_table);
EGOWAM_OPTIONS(action_head_table);
EGOWAM_OPTIONS(world_table);

}  // namespace

void check_positive(const std::string& source, const std::string& key, int64_t value) {
  check(value > 0, source, ": config key '", key, "' = ", value, " must be positive");
}

void check_divisible(const std::string& source, const std::string& width_key, int64_t width,
                     const std::string& heads_key, int64_t heads) {
  check(heads > 0 && width % heads == 0, source, ": config key '", width_key, "' = ", width,
        " is not divisible by '", heads_key, "' = ", heads);
}

ModelConfig ModelConfig::from_config(const Config& config) {
  ModelConfig m;
  m.source = config.source();
  if (config.has("model.image_size")) {
    auto size = config.get<std::vector<int64_t>>("model.image_size");
    check(size.size() == 2, m.source, ": config key 'model.image_size' must be [height, width], got ",
          size.size(), " values");
    m.image_height = size[0];
    m.image_width = size[1];
  }
  // Action dimension follows the data's rotation encoding unless set explicitly.
  m.action_dim = data::step_dims(data::rotation_rep_from_config(config));
  m.chunk_k = config.get<int64_t>("data.chunk_k", m.chunk_k);
  model_table().read(config, m);

  // Embodiments sorted by name, so ids do not depend on YAML merge order.
  Config embodiments = config.sub("model.embodiments");
  if (embodiments.root().IsMap()) {
    for (const auto& item : embodiments.root()) {
      EmbodimentSpec spec;
      spec.name = item.first.as<std::string>();
      embodiment_table().read(config, spec, spec.name);
      m.embodiments.push_back(spec);
    }
  }
  std::sort(m.embodiments.begin(), m.embodiments.end(),
            [](const EmbodimentSpec& a, const EmbodimentSpec& b) { return a.name < b.name; });

  vision_table().read(config, m.vision);
  if (!m.vision.dino_weights.empty() && m.vision.dino_weights.front() != '/') {
    const std::string beside =
        fs::join(std::filesystem::path(config.file()).parent_path().string(), m.vision.dino_weights);
    if (fs::exists(beside)) m.vision.dino_weights = beside;
  }
  proprio_table().read(config, m.proprio);
  trunk_table().read(config, m.trunk);
  action_head_table().read(config, m.action_head);

  const std::string weighting = config.get<std::string>("model.loss_weighting", "sample");
  if (weighting == "sample") m.loss_weighting = LossWeighting::kSample;
  else if (weighting == "embodiment") m.loss_weighting = LossWeighting::kEmbodiment;
  else fail(m.source, ": config key 'model.loss_weighting' = '", weighting, "' (sample | embodiment)");

  WorldSpec& w = m.world;
  world_table().read(config, w);
  // The head's own options: its entry reads and validates them.
  const WorldHeadEntry& entry = world_head(w.head, m.source + ": config key 'model.world.head'");
  if (entry.read_options) w.options = entry.read_options(config, w, m.source);
  m.validate();
  return m;
}

void ModelConfig::validate() const {
  const std::string& s = source;
  check(!embodiments.empty(), s, ": config key 'model.embodiments' is empty: no embodiment has stems");
  for (const auto& e : embodiments) embodiment_table().check_bounds(e, s, e.name);
  model_table().check_bounds(*this, s);
  vision_table().check_bounds(vision, s);
  proprio_table().check_bounds(proprio, s);
  trunk_table().check_bounds(trunk, s);
  action_head_table().check_bounds(action_head, s);
  world_table().check_bounds(world, s);
  check_positive(s, "model.image_size", std::min(image_height, image_width));
  check_positive(s, "data.chunk_k", chunk_k);
  // Settings that hold together.
  if (vision.ego_encoder == "dino")
    check(!vision.dino_weights.empty() && fs::exists(vision.dino_weights), s,
          ": config key 'model.vision.dino_weights' = '", vision.dino_weights,
          "': no such file (ego_encoder dino needs HF-named DINOv2 safetensors)");
  check(vision.base_width % vision.groups == 0, s, ": config key 'model.vision.base_width' = ", vision.base_width,
        " is not divisible by 'model.vision.groups' = ", vision.groups);
  check_divisible(s, "model.trunk.width", trunk.width, "model.trunk.heads", trunk.heads);
  check_divisible(s, "model.trunk.width", trunk.width, "model.vision.heads", vision.heads);
  // The 2D sin-cos positions of the vision stem split the width in four.
  check_divisible(s, "model.trunk.width", trunk.width, "4 (2D positions)", 4);
  check_divisible(s, "model.action_head.width", action_head.width, "model.action_head.heads", action_head.heads);
  world_head(world.head, s + ": config key 'model.world.head'");
  if (world.head == "none") return;
  check_divisible(s, "model.world.width", world.width, "model.world.heads", world.heads);
}

int64_t ModelConfig::embodiment_index(const std::string& name) const {
  for (size_t i = 0; i < embodiments.size(); ++i)
    if (embodiments[i].name == name) return static_cast<int64_t>(i);
  std::string known;
  for (const auto& e : embodiments) known += (known.empty() ? "" : ", ") + e.name;
  fail(source, ": no stems for embodiment '", name, "' (config key 'model.embodiments' has: ", known, ")");
}

const EmbodimentSpec& ModelConfig::embodiment(const std::string& name) const {
  return embodiments[static_cast<size_t>(embodiment_index(name))];
}

}  // namespace egowam::model
