#pragma once
// Encoder pretraining on a dataset's ego frames (no pretrained weights can be downloaded here):
//  - pretrain-vae: the pixel VAE (photometric reconstruction + KL), targets/pixel_vae.h;
//  - pretrain-dino: DINO self-distillation of a small ViT (targets/vit.h): student and EMA
//    teacher, teacher centring and sharpening, multi-crop (2 global + L local crops).
// Both write their weights as safetensors atomically (with the options in the metadata),
// show progress, and write the resolved config beside the weights (<out>.yaml).
#include <cstdint>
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
};

/// Trains the pixel VAE on the ego frames of `dataset_dirs` with the `targets.vae.*` and
/// `targets.pretrain_vae.*` keys of `config`; writes `out_path` (.safetensors).
PretrainReport pretrain_vae(const Config& config, const std::vector<std::string>& dataset_dirs,
                            const std::string& out_path);

/// DINO self-distillation of a ViT (`targets.pretrain_dino.*`); writes the teacher backbone
/// with HF Dinov2 key names to `out_path`, loadable by load_vit().
PretrainReport pretrain_dino(const Config& config, const std::vector<std::string>& dataset_dirs,
                             const std::string& out_path);

}  // namespace egowam::pipeline
