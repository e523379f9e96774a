#pragma once
// A 2-D convolution that can keep its weight packed in oneDNN's blocked layout for inference.
// LibTorch 1.13 reorders a plain weight into that layout on every CPU call; packed once, the
// vision stems' deep 3x3 convolutions at batch 1 ran 1.6x faster (512 channels at 7x7: 1.00 ->
// 0.62 ms on two threads) with bit-identical outputs (bench/RESULTS.md, session 16). Same
// parameters, initialisation and checkpoints as torch::nn::Conv2d.
#include <torch/torch.h>

namespace egowam::model {

class ConvImpl : public torch::nn::Conv2dImpl {
 public:
  using torch::nn::Conv2dImpl::Conv2dImpl;

  /// The packed weight where it is valid (see pack), else torch::nn::Conv2d's forward.
  torch::Tensor forward(const torch::Tensor& input);

  /// Packs the weight for inference: forward uses it only without autograd, in eval mode, on CPU
  /// float inputs, and while the weight is the same tensor at the same version (an in-place
  /// update through the tensor itself, a load or a move drops back to the plain path). A weight
  /// changed behind its version counter (a raw write) is not noticed: pack models whose weights
  /// stay fixed, as the policy does. No-op where oneDNN or the options (zero padding given as
  /// sizes) do not allow it.
  void pack();
  /// Drops the packed weight.
  void unpack();
  bool packed() const { return packed_.defined(); }

 private:
  torch::Tensor packed_;
  const void* packed_data_ = nullptr;
  uint32_t packed_version_ = 0;
  std::vector<int64_t> padding_, stride_, dilation_;  // the options' sizes, as the packed call takes them
};
TORCH_MODULE(Conv);

/// Packs (or unpacks) every Conv in `module` and its children; returns how many.
int64_t pack_convolutions(torch::nn::Module& module, bool pack = true);

}  // namespace egowam::model
