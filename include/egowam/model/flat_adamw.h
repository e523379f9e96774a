#pragma once
// AdamW over one contiguous buffer (the trainer's, the encoder pretraining's and bench model's optimiser).
//
// torch::optim::AdamW updates each parameter tensor with ~8 kernels, and clip_grad_norm_ adds a
// norm and a scale per tensor: for a small model of ~150 tensors that is ~1,500 tiny kernels per
// step, a large share of the step. FlatAdamW moves the trained weights, their gradients and the
// two moments into one buffer each (the parameters and the optimiser's per-parameter state become
// views into them), so that zeroing, clipping and the update are a handful of kernels over the
// whole model. The arithmetic is torch's AdamW (decoupled decay, bias correction) element by
// element. The state stays in `optimizer`'s own map, so its save() and torch::load() (checkpoints)
// work as before and a run resumes from either.
#include <torch/torch.h>

#include <cstdint>
#include <vector>

namespace egowam::model {

class FlatAdamW {
 public:
  /// `optimizer`: one parameter group of float tensors on one device, no amsgrad. It must outlive
  /// this object; nothing else may step it.
  explicit FlatAdamW(torch::optim::AdamW& optimizer);

  /// Zeroes every gradient (before bind(): as LibTorch 1.13's zero_grad, in place).
  void zero_grad();

  /// Called after a backward pass; the first call binds: the parameters with a gradient now are
  /// the trained ones (as torch's AdamW, which skips a parameter that never had one) and move into
  /// the flat buffers, with their state when a checkpoint restored it. Later calls check that no
  /// other parameter has received a gradient since.
  void bind();

  /// The L2 norm of all gradients; with `max_norm` > 0 they are then scaled by
  /// max_norm / (norm + 1e-6) where that is below 1 (as torch::nn::utils::clip_grad_norm_).
  double clip_grad_norm(double max_norm);

  /// One AdamW update with the learning rate in the optimiser's parameter group.
  void step();

  /// The gradients of the trained parameters, one contiguous 1-D tensor (after bind()).
  torch::Tensor& flat_grad() { return grad_; }
  /// The trained parameters in the order of the flat buffers (after bind()).
  const std::vector<torch::Tensor>& trained() const { return trained_; }
  bool bound() const { return bound_; }

 private:
  torch::optim::AdamW& optimizer_;
  std::vector<torch::Tensor> trained_, untrained_;
  std::vector<torch::optim::AdamWParamState*> states_;  // the trained parameters' entries in optimizer_'s map
  torch::Tensor param_, grad_, exp_avg_, exp_avg_sq_, denom_;
  int64_t step_ = 0;
  bool bound_ = false;
};

}  // namespace egowam::model
