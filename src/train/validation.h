#pragma once
// The held-out losses both the trainer and validate_checkpoint compute (train/validate.h).
// Private to src/train/.
#include <torch/torch.h>

#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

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

/// Sums of the per-(sample, step, tracked arm) errors of sampled action chunks against the
/// demonstrated ones, in physical units; the means are NaN when nothing was counted.
/// `holding_*`: the (sample, arm) pairs whose demonstrated gripper is closed (>= 0.5) at the
/// chunk's first step (carrying the object: transport and placing).
struct ChunkErrors {
  double pos_m = 0, rot_rad = 0, grip = 0;
  int64_t count = 0;
  double holding_pos_m = 0;
  int64_t holding_count = 0;

  double pos_mm() const { return count ? 1000.0 * pos_m / count : std::nan(""); }
  double holding_pos_mm() const { return holding_count ? 1000.0 * holding_pos_m / holding_count : std::nan(""); }
  double rot_deg() const { return count ? rot_rad / count * 180.0 / M_PI : std::nan(""); }
  double grip_mean() const { return count ? grip / count : std::nan(""); }
  ChunkErrors& operator+=(const ChunkErrors& o) {
    pos_m += o.pos_m, rot_rad += o.rot_rad, grip += o.grip, count += o.count;
    holding_pos_m += o.holding_pos_m, holding_count += o.holding_count;
    return *this;
  }
};

/// The errors of `sampled` ([B, k, D], normalised model output for `refs`) against the
/// demonstrated chunks of `source`, read unnormalised, so that a degenerate dimension (which a
/// policy can only return as its midpoint) still counts its true error. `mask` [B, D] as
/// EmbodimentBatch::action_mask (undefined: every arm counts).
ChunkErrors chunk_errors(const EmbodimentSource& source, const std::vector<SampleRef>& refs, torch::Tensor sampled,
                         torch::Tensor mask);

/// The names validation_losses() gives embodiment `e`'s values, in metrics.csv column order.
std::vector<std::string> validation_columns(const std::string& e, bool world_head);

/// The losses of `wam` on `samples` frames per source spread evenly, with the draws of
/// (seed, "val/<embodiment>"), in eval mode and without gradients; the global generator and
/// the module's training mode are restored, so that validating changes nothing in training.
/// Also the errors of sampled chunks (model.action_head.steps Euler steps from the noise of
/// (seed, "val-sample/<embodiment>")) against the demonstrated ones in physical units, over the
/// tracked arms and every step: "val/pos_mm/<e>" (end-effector position, mm), "val/rot_deg/<e>"
/// (geodesic angle, degrees), "val/grip/<e>" (|closure difference|, 0..1) and
/// "val/pos_mm_holding/<e>" (position, over the chunks that start holding the object). The losses say how
/// well the velocity field fits; these say how far from the demonstration the policy would go.
std::map<std::string, double> validation_losses(model::WamImpl& wam, const ValidationSources& sources, uint64_t seed,
                                                int64_t samples, const torch::Device& device);

}  // namespace egowam::train
