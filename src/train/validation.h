#pragma once
// The held-out losses both the trainer and validate_checkpoint compute (train/validate.h).
// Private to src/train/.
#include <torch/torch.h>

#include <map>
#include <memory>
#include <string>

#include "egowam/model/wam.h"
#include "egowam/train/loader.h"

namespace egowam::train {

using ValidationSources = std::map<std::string, std::unique_ptr<EmbodimentSource>>;

/// Sources over every episode of train.val.data-style folders, normalised with `stats`
/// (the training data's), never augmented. Errors name the embodiment's key.
ValidationSources validation_sources(const std::map<std::string, std::vector<io::EpisodeEntry>>& episodes,
                                     const std::map<std::string, data::ChunkSpec>& specs,
                                     const data::NormalizerStats& stats, LoaderOptions options,
                                     const std::string& what);

/// The losses of `wam` on `samples` frames per source spread evenly, with the draws of
/// (seed, "val/<embodiment>"), in eval mode and without gradients; the global generator and
/// the module's training mode are restored, so that validating changes nothing in training.
std::map<std::string, double> validation_losses(model::WamImpl& wam, const ValidationSources& sources, uint64_t seed,
                                                int64_t samples, const torch::Device& device);

}  // namespace egowam::train
