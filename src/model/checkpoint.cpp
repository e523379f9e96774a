#include "egowam/model/checkpoint.h"

#include <nlohmann/json.hpp>

#include <filesystem>

#include "egowam/core/fs.h"
#include "egowam/io/safetensors.h"
#include "egowam/io/state_dict.h"
#include "egowam/model/model_config.h"
#include "egowam/model/wam.h"

namespace egowam::model {
namespace {

// Format version 1 kept weights in a torch::serialize archive (weights.pt).
std::map<std::string, torch::Tensor> read_version1_weights(const std::string& path) {
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path, torch::kCPU);  // tensors saved from a GPU load on a CPU-only build too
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


}  // namespace

void save_checkpoint(const std::string& dir, const torch::nn::Module& module, const Config& config,
                     const data::NormalizerStats& stats) {
  fs::AtomicPath out(dir);
  fs::ensure_dir(out.tmp());
  const std::map<std::string, torch::Tensor> tensors = io::module_state(module);
  io::save_safetensors(fs::join(out.tmp(), kWeightsFile), tensors,
                       {{"format", kCheckpointFormat}, {"version", std::to_string(kCheckpointVersion)}});
  // A DINO ego encoder travels with the checkpoint, so inference needs no other file.
  Config saved_config = config;
  const ModelConfig model = ModelConfig::from_config(config);
  if (model.vision.ego_encoder == "dino") {
    const std::string weights = model.vision.dino_weights;
    std::filesystem::copy_file(weights, fs::join(out.tmp(), kEgoEncoderFile),
                               std::filesystem::copy_options::overwrite_existing);
    saved_config.set("model.vision.dino_weights", std::string(kEgoEncoderFile));
  }
  saved_config.save(fs::join(out.tmp(), "config.yaml"));
  stats.save(fs::join(out.tmp(), "stats.json"));
  nlohmann::json meta = {{"format", kCheckpointFormat},
                         {"version", kCheckpointVersion},
                         {"world_head", model.world.head},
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
  io::LoadStateOptions options;
  options.what = "checkpoint weights";
  options.prefix = prefix;
  options.exact_dtype = true;
  io::load_state(module, saved, path, options);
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
  io::LoadStateOptions options;
  options.what = "EMA weights";
  options.buffers = false;  // EMA averages the parameters
  options.exact_dtype = true;
  io::load_state(module, saved, path, options);
  return true;
}

Config load_checkpoint_config(const std::string& dir) {
  check(fs::is_directory(dir), dir, ": no such checkpoint folder");
  const std::string path = fs::join(dir, "config.yaml");
  check(fs::exists(path), dir, ": not a checkpoint folder (no config.yaml)");
  // A run folder whose training stopped before its first checkpoint has a config.yaml too.
  check(fs::exists(fs::join(dir, kWeightsFile)) || fs::exists(fs::join(dir, "weights.pt")), dir,
        ": a run folder without a checkpoint (its training stopped before the first one; --resume it)");
  return Config::load(path);
}

}  // namespace egowam::model
