#pragma once
// Held-out losses: the action (and world) loss of a model on fixed frames of datasets it did
// not train on, with fixed flow-matching draws, no augmentation and dropout off. The trainer
// logs them every train.val.every steps (TrainerOptions::val_every); `egowam validate` computes
// them for any checkpoint, with the same frames and draws, so its numbers equal the run's
// own at that step. Torch-free header.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace egowam::train {

struct ValidateOptions {
  std::string checkpoint;  ///< a run's checkpoints/step_N
  /// Embodiment -> dataset folders whose every episode is held out (train.val.data's form);
  /// empty: the checkpoint config's train.val.data.
  std::map<std::string, std::vector<std::string>> data;
  int64_t samples = 128;   ///< frames per embodiment, spread evenly (train.val.samples)
  std::string weights = "raw";  ///< raw (what the trainer validates) | ema | auto
  std::string device = "cpu";
};

/// "val/action/<embodiment>" (and "val/world/<embodiment>" with a world head) -> mean loss;
/// "val/pos_mm/", "val/pos_mm_holding/", "val/rot_deg/", "val/grip/<embodiment>" -> the mean
/// errors of sampled chunks against the demonstrated ones (src/train/validation.h).
std::map<std::string, double> validate_checkpoint(const ValidateOptions& options);

}  // namespace egowam::train
