#pragma once
// Encoder pretraining on a dataset's ego frames (no pretrained weights can be downloaded here).
// An encoder is a plug-in: one file under src/pipeline/encoders/<name>_encoder.cpp with its
// pretraining and its registry entry, listed once in encoders.cpp. A target kind names the
// encoder whose weights it reads (targets::TargetKind::encoder); the verb `egowam
// pretrain-<name>` and the study's encoders/<name>.safetensors come from the registry.
//  - vae: the pixel VAE (photometric reconstruction + KL), targets/pixel_vae.h;
//  - dino: DINO self-distillation of a small ViT (targets/vit.h): student and EMA teacher,
//    teacher centring and sharpening, multi-crop (2 global + L local crops).
// Each writes its weights as safetensors atomically (with the options in the metadata), shows
// progress, and writes the resolved config beside the weights (<out>.yaml).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace egowam {
class Config;
}

namespace egowam::pipeline {

/// Losses of a pretraining run.
struct PretrainReport {
  std::vector<double> losses;  // one per step
  std::string weights_path;
  double first_loss() const;  // mean of the first 10% of steps
  double last_loss() const;   // mean of the last 10% of steps

  // DINO only, one per step, in nats: the teacher's mean per-image entropy (ln K when its
  // output is uniform) and the entropy of its batch-mean distribution (near 0 when every
  // image lands on the same prototype). A healthy run has the first well below ln K and the
  // second well above 0.
  std::vector<double> teacher_entropy, teacher_batch_entropy;
  int64_t prototypes = 0;  // K
  /// "uniform", "one-hot" or "" (not collapsed), judged on the last 10% of steps.
  std::string collapse() const;
  /// One line for logs: first and last loss, and the collapse where there is one.
  std::string summary() const;
};

/// Trains an encoder on the ego frames of some datasets with its `options` keys; writes the
/// weights to the path given (.safetensors).
using PretrainFn = std::function<PretrainReport(const Config& config, const std::vector<std::string>& dataset_dirs,
                                                const std::string& out_path)>;

struct Encoder {
  std::string name;     ///< the verb's pretrain-<name>, the study's encoders/<name>.safetensors
  std::string options;  ///< the prefix of its pretraining keys (targets.pretrain_<name>)
  std::string help;     ///< the verb's one line
  PretrainFn pretrain;
};

/// The encoders' entries, one function per encoder file.
Encoder vae_encoder();
Encoder dino_encoder();
/// Every encoder, in registry order.
const std::vector<Encoder>& encoder_registry();
/// The encoder named `name`; throws listing the known ones.
const Encoder& encoder(const std::string& name);

/// Trains the pixel VAE on the ego frames of `dataset_dirs` with the `targets.vae.*` and
/// `targets.pretrain_vae.*` keys of `config`; writes `out_path` (.safetensors).
PretrainReport pretrain_vae(const Config& config, const std::vector<std::string>& dataset_dirs,
                            const std::string& out_path);

/// DINO self-distillation of a ViT (`targets.pretrain_dino.*`); writes the teacher backbone
/// with HF Dinov2 key names to `out_path`, loadable by load_vit().
PretrainReport pretrain_dino(const Config& config, const std::vector<std::string>& dataset_dirs,
                             const std::string& out_path);

}  // namespace egowam::pipeline
