#pragma once
// What the trainer logs about a step besides its losses: the transfer diagnostics of
// train.diagnostics_every (per-embodiment gradient norms per module group, their cosines over
// the shared groups, and the action and world terms' gradients over the encoder), the weights
// checksum data-parallel ranks compare, and the loss figure.
#include <map>
#include <string>
#include <vector>

#include "egowam/model/wam.h"

namespace egowam::train {

/// The groups below the heads, which every loss term's gradient reaches, and their union
/// "encoder": the grad_term/... and grad_cos_term/... columns.
std::vector<std::string> encoder_grad_groups();

/// Per-embodiment gradient norms per module group (kGradGroups) and, with two or more
/// `embodiments`, the cosine of the first two's gradients over the shared groups; with a world
/// head, the action and (lambda-weighted) world terms' gradient norms over the encoder groups
/// and their cosine. Keeps the graph (retain_graph) for the step's own backward.
std::map<std::string, double> transfer_diagnostics(model::WamImpl& wam, const model::LossTerms& terms,
                                                   const std::vector<std::string>& embodiments);

/// Sum and sum of squares of every weight, in double: equal on every rank unless the ranks
/// stepped differently.
double weights_checksum(model::WamImpl& wam);

/// <run>/loss.png from <run>/metrics.csv (losses only; a failed plot is a warning).
void plot_losses(const std::string& run_dir);

}  // namespace egowam::train
