#pragma once
// Checkpoint folder (written atomically: it appears complete or not at all):
//   weights.safetensors  one tensor per dotted parameter/buffer name, metadata format + version
//   config.yaml          the resolved config the model was built from
//   stats.json           the normaliser (data::NormalizerStats) used for its inputs and outputs
//   meta.json            format, version, world head, parameter counts per part
// The trainer adds optimizer.pt, trainer_state.pt (RNG, step) and ema.safetensors beside them.
#include <torch/torch.h>

#include <string>

#include "egowam/core/config.h"
#include "egowam/data/normalizer.h"

namespace egowam::model {

inline constexpr const char* kCheckpointFormat = "egowam-checkpoint";
inline constexpr int kCheckpointVersion = 2;  // 2: weights as safetensors (1: weights.pt)
inline constexpr const char* kWeightsFile = "weights.safetensors";
/// With model.vision.ego_encoder = dino: the ViT's safetensors, copied beside the weights
/// (the saved config names it relative to the checkpoint folder).
inline constexpr const char* kEgoEncoderFile = "ego_encoder.safetensors";
/// Written by the trainer when train.ema_decay > 0: the exponential moving average of every
/// parameter (not buffers), metadata format kEmaFormat.
inline constexpr const char* kEmaFile = "ema.safetensors";
inline constexpr const char* kEmaFormat = "egowam-ema";

/// Writes a checkpoint of `module` (a Wam) to folder `dir`, replacing it atomically.
void save_checkpoint(const std::string& dir, const torch::nn::Module& module, const Config& config,
                     const data::NormalizerStats& stats);

/// Copies every parameter and buffer of `module` whose name starts with `prefix` from
/// dir/weights.safetensors; tensors in the file that the module lacks (e.g. the world head when
/// building a policy) are skipped. Throws egowam::Error naming the file and the key on a
/// missing tensor, a shape or dtype mismatch, or a file that is not an egowam checkpoint.
/// Version-1 checkpoints (weights.pt, a torch archive) are still read.
void load_weights(const std::string& dir, torch::nn::Module& module, const std::string& prefix = "");

/// Which weights inference (policy, analysis) uses.
enum class InferenceWeights { kAuto, kRaw, kEma };
/// "auto" | "raw" | "ema"; anything else throws naming `what` and the value.
InferenceWeights parse_inference_weights(const std::string& name, const std::string& what);

/// load_weights, then with kEma, or kAuto and a dir/ema.safetensors present, every parameter of
/// `module` is overwritten by its moving average (buffers stay the trained ones). kEma without
/// the file throws naming it. Returns whether the moving average was loaded.
bool load_inference_weights(const std::string& dir, torch::nn::Module& module,
                            InferenceWeights weights = InferenceWeights::kAuto);

/// The checkpoint's resolved config (dir/config.yaml).
Config load_checkpoint_config(const std::string& dir);  // one-line errors: no folder, no config, no weights

}  // namespace egowam::model
