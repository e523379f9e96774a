#include "egowam/model/checkpoint.h"

#include <nlohmann/json.hpp>

#include <filesystem>

#include "egowam/core/fs.h"
#include "egowam/io/safetensors.h"
#include "egowam/model/model_config.h"
#include "egowam/model/wam.h"

namespace egowam::model {
namespace {

// Format version 1 kept weights in a torch::serialize archive (weights.pt).
std::map<std::string, torch::Tensor> read_version1_weights(const std::string& path) {
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    fail(path, ": cannot read checkpoint weights: ", e.msg());
  }
  std::map<std::string, torch::Tensor> out;
  for (const auto& key : archive.keys()) {
    torch::Tensor t;
    if (archive.try_read(key, t, false) || archive.try_read(key, t, true)) out[key] = t;
  }
  return out;
}

// Copies saved[name] into dst after checking it exists with dst's shape and dtype; errors name `path`.
void copy_checked(const std::string& path, const std::map<std::string, torch::Tensor>& saved, const std::string& name,
                  torch::Tensor& dst) {
  auto it = saved.find(name);
  check(it != saved.end(), path, ": checkpoint has no tensor '", name, "'");
  check(it->second.sizes() == dst.sizes(), path, ": tensor '", name, "' has shape ", it->second.sizes(),
        ", the model expects ", dst.sizes());
  check(it->second.scalar_type() == dst.scalar_type(), path, ": tensor '", name, "' has dtype ",
        it->second.scalar_type(), ", the model expects ", dst.scalar_type());
  dst.copy_(it->second);
}

}  // namespace

void save_checkpoint(const std::string& dir, const torch::nn::Module& module, const Config& config,
                     const data::NormalizerStats& stats) {
  fs::AtomicPath out(dir);
  fs::ensure_dir(out.tmp());
  std::map<std::string, torch::Tensor> tensors;
  for (const auto& item : module.named_parameters(true)) tensors[item.key()] = item.value().detach();
  for (const auto& item : module.named_buffers(true)) tensors[item.key()] = item.value().detach();
  io::save_safetensors(fs::join(out.tmp(), kWeightsFile), tensors,
                       {{"format", kCheckpointFormat}, {"version", std::to_string(kCheckpointVersion)}});
  // A DINO ego encoder travels with the checkpoint, so inference needs no other file.
  Config saved_config = config;
  if (config.get<std::string>("model.vision.ego_encoder", "resnet") == "dino") {
    const std::string weights = ModelConfig::from_config(config).vision.dino_weights;
    std::filesystem::copy_file(weights, fs::join(out.tmp(), kEgoEncoderFile),
                               std::filesystem::copy_options::overwrite_existing);
    saved_config.set("model.vision.dino_weights", std::string(kEgoEncoderFile));
  }
  saved_config.save(fs::join(out.tmp(), "config.yaml"));
  stats.save(fs::join(out.tmp(), "stats.json"));
  nlohmann::json meta = {{"format", kCheckpointFormat},
                         {"version", kCheckpointVersion},
                         {"world_head", config.get<std::string>("model.world.head", "none")},
                         {"parameters",
                          {{"total", parameter_count(module)},
                           {"stems", parameter_count(module, "stem_")},
                           {"trunk", parameter_count(module, "trunk.")},
                           {"action_head", parameter_count(module, "action_head.")},
                           {"world_head", parameter_count(module, "world_head.")}}}};
  fs::write_text_atomic(fs::join(out.tmp(), "meta.json"), meta.dump(2) + "\n");
  out.commit();
}

void load_weights(const std::string& dir, torch::nn::Module& module, const std::string& prefix) {
  std::string path = fs::join(dir, kWeightsFile);
  std::map<std::string, torch::Tensor> saved;
  if (!fs::exists(path) && fs::exists(fs::join(dir, "weights.pt"))) {
    path = fs::join(dir, "weights.pt");
    saved = read_version1_weights(path);
  } else {
    check(fs::exists(path), path, ": checkpoint weights not found");
    std::map<std::string, std::string> metadata;
    saved = io::load_safetensors(path, &metadata);
    check(metadata["format"] == kCheckpointFormat, path, ": metadata 'format' is '", metadata["format"],
          "', expected '", kCheckpointFormat, "'");
  }
  torch::NoGradGuard no_grad;
  for (auto& item : module.named_parameters(true))
    if (item.key().rfind(prefix, 0) == 0) copy_checked(path, saved, item.key(), item.value());
  for (auto& item : module.named_buffers(true))
    if (item.key().rfind(prefix, 0) == 0) copy_checked(path, saved, item.key(), item.value());
}

InferenceWeights parse_inference_weights(const std::string& name, const std::string& what) {
  if (name == "auto") return InferenceWeights::kAuto;
  if (name == "raw") return InferenceWeights::kRaw;
  if (name == "ema") return InferenceWeights::kEma;
  fail(what, " = '", name, "': expected auto, raw or ema");
}

bool load_inference_weights(const std::string& dir, torch::nn::Module& module, InferenceWeights weights) {
  load_weights(dir, module);
  const std::string path = fs::join(dir, kEmaFile);
  if (weights == InferenceWeights::kRaw || (weights == InferenceWeights::kAuto && !fs::exists(path))) return false;
  check(fs::exists(path), path, ": EMA weights asked for but not found (train with train.ema_decay > 0)");
  std::map<std::string, std::string> metadata;
  const auto saved = io::load_safetensors(path, &metadata);
  check(metadata["format"] == kEmaFormat, path, ": metadata 'format' is '", metadata["format"], "', expected '",
        kEmaFormat, "'");
  torch::NoGradGuard no_grad;
  for (auto& item : module.named_parameters(true)) copy_checked(path, saved, item.key(), item.value());
  return true;
}

Config load_checkpoint_config(const std::string& dir) {
  const std::string path = fs::join(dir, "config.yaml");
  check(fs::exists(path), dir, ": not a checkpoint folder (no config.yaml)");
  return Config::load(path);
}

}  // namespace egowam::model
