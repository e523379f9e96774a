#include "egowam/model/model_config.h"

#include <algorithm>
#include <filesystem>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"

#include "egowam/data/action_chunk.h"
#include "egowam/model/world_heads/registry.h"

namespace egowam::model {
namespace {

// Reads an optional key into `field`, keeping the default when absent.
template <typename T>
void read(const Config& config, const std::string& key, T& field) {
  field = config.get<T>(key, field);
}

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
  read(config, "model.action_dim", m.action_dim);
  read(config, "data.chunk_k", m.chunk_k);
  read(config, "model.action_tokens", m.action_tokens);
  read(config, "model.future_tokens", m.future_tokens);

  // Embodiments sorted by name, so ids do not depend on YAML merge order.
  Config embodiments = config.sub("model.embodiments");
  if (embodiments.root().IsMap()) {
    for (const auto& item : embodiments.root()) {
      EmbodimentSpec spec;
      spec.name = item.first.as<std::string>();
      std::string prefix = "model.embodiments." + spec.name + ".";
      spec.proprio_dim = config.get<int64_t>(prefix + "proprio_dim");
      read(config, prefix + "wrist_cameras", spec.wrist_cameras);
      read(config, prefix + "action_loss_weight", spec.action_loss_weight);
      m.embodiments.push_back(spec);
    }
  }
  std::sort(m.embodiments.begin(), m.embodiments.end(),
            [](const EmbodimentSpec& a, const EmbodimentSpec& b) { return a.name < b.name; });

  read(config, "model.vision.base_width", m.vision.base_width);
  read(config, "model.vision.tokens", m.vision.tokens);
  read(config, "model.vision.groups", m.vision.groups);
  read(config, "model.vision.heads", m.vision.heads);
  read(config, "model.vision.max_pool", m.vision.max_pool);
  read(config, "model.vision.last_stride", m.vision.last_stride);
  read(config, "model.vision.ego_encoder", m.vision.ego_encoder);
  read(config, "model.vision.dino_weights", m.vision.dino_weights);
  read(config, "model.vision.dino_heads", m.vision.dino_heads);
  read(config, "model.vision.freeze", m.vision.freeze);
  if (!m.vision.dino_weights.empty() && m.vision.dino_weights.front() != '/') {
    const std::string beside =
        fs::join(std::filesystem::path(config.file()).parent_path().string(), m.vision.dino_weights);
    if (fs::exists(beside)) m.vision.dino_weights = beside;
  }
  read(config, "model.proprio.tokens", m.proprio.tokens);
  read(config, "model.proprio.hidden", m.proprio.hidden);
  read(config, "model.trunk.width", m.trunk.width);
  read(config, "model.trunk.depth", m.trunk.depth);
  read(config, "model.trunk.heads", m.trunk.heads);
  read(config, "model.trunk.mlp_ratio", m.trunk.mlp_ratio);
  read(config, "model.trunk.dropout", m.trunk.dropout);
  read(config, "model.trunk.drop_path", m.trunk.drop_path);
  read(config, "model.action_head.width", m.action_head.width);
  read(config, "model.action_head.depth", m.action_head.depth);
  read(config, "model.action_head.heads", m.action_head.heads);
  read(config, "model.action_head.steps", m.action_head.steps);
  read(config, "model.action_head.tau_min", m.action_head.tau_min);

  std::string weighting = "sample";
  read(config, "model.loss_weighting", weighting);
  if (weighting == "sample") m.loss_weighting = LossWeighting::kSample;
  else if (weighting == "embodiment") m.loss_weighting = LossWeighting::kEmbodiment;
  else fail(m.source, ": config key 'model.loss_weighting' = '", weighting, "' (sample | embodiment)");

  WorldSpec& w = m.world;
  read(config, "model.world.head", w.head);
  read(config, "model.world.lambda", w.lambda);
  read(config, "model.action_weight", w.action_weight);
  read(config, "model.world.init_from", w.init_from);
  read(config, "model.world.width", w.width);
  read(config, "model.world.depth", w.depth);
  read(config, "model.world.heads", w.heads);
  read(config, "model.world.mlp_ratio", w.mlp_ratio);
  read(config, "model.world.steps", w.steps);
  // The head's own options: its entry reads and validates them.
  const WorldHeadEntry& entry = world_head(w.head, m.source + ": config key 'model.world.head'");
  if (entry.read_options) w.options = entry.read_options(config, w, m.source);
  m.validate();
  return m;
}

void ModelConfig::validate() const {
  const std::string& s = source;
  check(!embodiments.empty(), s, ": config key 'model.embodiments' is empty: no embodiment has stems");
  for (const auto& e : embodiments) {
    check_positive(s, "model.embodiments." + e.name + ".proprio_dim", e.proprio_dim);
    check(e.wrist_cameras == 0 || e.wrist_cameras == 2, s, ": config key 'model.embodiments.", e.name,
          ".wrist_cameras' = ", e.wrist_cameras, " must be 0 or 2");
    check(e.action_loss_weight >= 0, s, ": config key 'model.embodiments.", e.name, ".action_loss_weight' = ",
          e.action_loss_weight, " must be >= 0");
  }
  check_positive(s, "model.image_size", std::min(image_height, image_width));
  check_positive(s, "model.action_dim", action_dim);
  check_positive(s, "data.chunk_k", chunk_k);
  check_positive(s, "model.action_tokens", action_tokens);
  check_positive(s, "model.future_tokens", future_tokens);
  check_positive(s, "model.vision.base_width", vision.base_width);
  check(vision.last_stride == 1 || vision.last_stride == 2, s, ": config key 'model.vision.last_stride' = ",
        vision.last_stride, " (1 or 2)");
  check_positive(s, "model.vision.tokens", vision.tokens);
  check(vision.ego_encoder == "resnet" || vision.ego_encoder == "dino", s, ": config key 'model.vision.ego_encoder' = '",
        vision.ego_encoder, "' must be resnet or dino");
  if (vision.ego_encoder == "dino")
    check(!vision.dino_weights.empty() && fs::exists(vision.dino_weights), s,
          ": config key 'model.vision.dino_weights' = '", vision.dino_weights,
          "': no such file (ego_encoder dino needs HF-named DINOv2 safetensors)");
  check(vision.groups > 0 && vision.base_width % vision.groups == 0, s, ": config key 'model.vision.base_width' = ",
        vision.base_width, " is not divisible by 'model.vision.groups' = ", vision.groups);
  check_positive(s, "model.proprio.tokens", proprio.tokens);
  check_positive(s, "model.trunk.depth", trunk.depth);
  check_divisible(s, "model.trunk.width", trunk.width, "model.trunk.heads", trunk.heads);
  check_divisible(s, "model.trunk.width", trunk.width, "model.vision.heads", vision.heads);
  // The 2D sin-cos positions of the vision stem split the width in four.
  check_divisible(s, "model.trunk.width", trunk.width, "4 (2D positions)", 4);
  check(trunk.drop_path >= 0 && trunk.drop_path < 1, s, ": config key 'model.trunk.drop_path' = ", trunk.drop_path,
        " must be in [0, 1)");
  check_positive(s, "model.action_head.depth", action_head.depth);
  check_divisible(s, "model.action_head.width", action_head.width, "model.action_head.heads", action_head.heads);
  check_positive(s, "model.action_head.steps", action_head.steps);
  check(action_head.tau_min > 0 && action_head.tau_min < 1, s, ": config key 'model.action_head.tau_min' = ",
        action_head.tau_min, " must be in (0, 1)");

  world_head(world.head, s + ": config key 'model.world.head'");
  check(world.action_weight >= 0, s, ": config key 'model.action_weight' = ", world.action_weight, " must be >= 0");
  if (world.head == "none") return;
  check(world.lambda >= 0, s, ": config key 'model.world.lambda' = ", world.lambda, " must be >= 0");
  check_positive(s, "model.world.depth", world.depth);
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
