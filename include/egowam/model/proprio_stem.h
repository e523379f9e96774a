#pragma once
// Proprioception stem: an MLP per embodiment from the normalised proprio vector to a few tokens.
#include <torch/torch.h>

#include "egowam/model/dense.h"

namespace egowam::model {

struct ProprioStemOptions {
  ProprioStemOptions(int64_t input_dim, int64_t tokens, int64_t width)
      : input_dim_(input_dim), tokens_(tokens), width_(width) {}
  /// Length of the proprio vector d_p.
  TORCH_ARG(int64_t, input_dim);
  /// Output tokens.
  TORCH_ARG(int64_t, tokens);
  /// Token width (the trunk's).
  TORCH_ARG(int64_t, width);
  /// Hidden width of the MLP. Default: 128
  TORCH_ARG(int64_t, hidden) = 128;
};

class ProprioStemImpl : public torch::nn::Module {
 public:
  explicit ProprioStemImpl(const ProprioStemOptions& options);
  /// proprio [B, d_p] -> tokens [B, tokens, width].
  torch::Tensor forward(const torch::Tensor& proprio);
  ProprioStemOptions options;

 private:
  Dense fc1_ = nullptr, fc2_ = nullptr;
};
TORCH_MODULE(ProprioStem);

}  // namespace egowam::model
