#pragma once
// Normalisation layers in their weights' precision. Under bf16 autocast a linear or a
// convolution returns bf16, and LibTorch 1.13's CPU layer_norm / group_norm kernels take no
// bf16 input with fp32 weights (CUDA autocast casts both norms to fp32 itself): the input is
// cast to the weights' dtype first. A no-op when the dtypes agree or the norm has no weights.
#include <torch/torch.h>

namespace egowam::model {

template <typename Norm>
torch::Tensor normed(Norm& norm, const torch::Tensor& x) {
  const torch::Tensor& w = norm->weight;
  return norm->forward(w.defined() && x.scalar_type() != w.scalar_type() ? x.to(w.scalar_type()) : x);
}

}  // namespace egowam::model
