#include "egowam/model/vision_stem.h"
#include "egowam/model/norm.h"

#include "egowam/model/embedding.h"

namespace egowam::model {
namespace {

torch::nn::GroupNorm group_norm(int64_t groups, int64_t channels) {
  return torch::nn::GroupNorm(torch::nn::GroupNormOptions(std::min(groups, channels), channels));
}


Conv conv(int64_t in, int64_t out, int64_t kernel, int64_t stride) {
  return Conv(torch::nn::Conv2dOptions(in, out, kernel).stride(stride).padding(kernel / 2).bias(false));
}

// ResNet basic block (two 3x3 convs) with GroupNorm and a 1x1 projection when the shape changes.
class BasicBlockImpl : public torch::nn::Module {
 public:
  BasicBlockImpl(int64_t in, int64_t out, int64_t stride, int64_t groups) {
    conv1_ = register_module("conv1", conv(in, out, 3, stride));
    norm1_ = register_module("norm1", group_norm(groups, out));
    conv2_ = register_module("conv2", conv(out, out, 3, 1));
    norm2_ = register_module("norm2", group_norm(groups, out));
    if (stride != 1 || in != out) {
      down_ = register_module("down", conv(in, out, 1, stride));
      down_norm_ = register_module("down_norm", group_norm(groups, out));
    }
  }
  torch::Tensor forward(const torch::Tensor& x) {  // [B, in, H, W] -> [B, out, H/s, W/s]
    auto y = torch::relu(normed(norm1_, conv1_->forward(x)));
    y = normed(norm2_, conv2_->forward(y));
    auto skip = down_ ? normed(down_norm_, down_->forward(x)) : x;
    return torch::relu(y + skip);
  }

 private:
  Conv conv1_ = nullptr, conv2_ = nullptr, down_ = nullptr;
  torch::nn::GroupNorm norm1_ = nullptr, norm2_ = nullptr, down_norm_ = nullptr;
};
TORCH_MODULE(BasicBlock);

}  // namespace

torch::Tensor max_pool_3x3_stride2(const torch::Tensor& x) {
  if (!x.device().is_cpu() || x.scalar_type() != torch::kFloat || !at::hasMKLDNN() ||
      !at::globalContext().userEnabledMkldnn())  // core/runtime.h guard_convolution_gradients
    return torch::max_pool2d(x, 3, 2, 1);
  return at::mkldnn_max_pool2d(x.contiguous().to_mkldnn(), {3, 3}, {2, 2}, {1, 1}).to_dense();
}

VisionStemImpl::VisionStemImpl(const VisionStemOptions& options_) : options(options_) {
  const int64_t w = options.base_width(), g = options.groups(), d = options.width();
  int64_t in = w;
  if (options.encoder() == "dino") {
    TORCH_CHECK(!options.dino_weights().empty(), "vision stem: encoder 'dino' needs dino_weights");
    vit_ = register_module("vit", targets::load_vit(options.dino_weights(), options.dino_heads()));
    if (options.freeze())
      for (auto& p : vit_->parameters()) p.requires_grad_(false);
    in = vit_->options.dim();
  } else {
    TORCH_CHECK(options.encoder() == "resnet", "vision stem: unknown encoder '", options.encoder(), "'");
    conv1_ = register_module("conv1", conv(3, w, 7, 2));
    norm1_ = register_module("norm1", group_norm(g, w));
    stages_ = torch::nn::Sequential();
    const int64_t widths[4] = {w, 2 * w, 4 * w, 8 * w};
    const int64_t strides[4] = {1, 2, 2, options.last_stride()};
    for (int s = 0; s < 4; ++s) {
      stages_->push_back(BasicBlock(in, widths[s], strides[s], g));
      stages_->push_back(BasicBlock(widths[s], widths[s], 1, g));
      in = widths[s];
    }
    register_module("stages", stages_);
  }
  proj_ = register_module("proj", Conv(torch::nn::Conv2dOptions(in, d, 1)));
  queries_ = register_parameter("queries", torch::randn({options.tokens(), d}) * 0.02);
  norm_q_ = register_module("norm_q", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  norm_kv_ = register_module("norm_kv", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  attn_ = register_module("attn", Attention(AttentionOptions(d, options.heads()).context_width(d)));
  norm_mlp_ = register_module("norm_mlp", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  fc1_ = register_module("fc1", Dense(d, 4 * d));
  fc2_ = register_module("fc2", Dense(4 * d, d));
  mean_ = register_buffer("mean", torch::tensor({0.485f, 0.456f, 0.406f}).view({1, 3, 1, 1}));
  std_ = register_buffer("std", torch::tensor({0.229f, 0.224f, 0.225f}).view({1, 3, 1, 1}));
}

torch::Tensor VisionStemImpl::features(const torch::Tensor& images) {
  TORCH_CHECK(images.dim() == 4 && images.size(1) == 3, "vision stem expects [B, 3, H, W] images, got ",
              images.sizes());
  auto x = (images - mean_) / std_;                                       // [B, 3, H, W]
  if (vit_) {
    auto run = [&] {
      auto o = vit_->forward_features(x);                                 // patches [B, gh gw, D]
      return o.patches.transpose(1, 2).reshape({x.size(0), -1, o.grid_h, o.grid_w});
    };
    if (!options.freeze()) return run();
    torch::NoGradGuard no_grad;
    return run();
  }
  x = torch::relu(normed(norm1_, conv1_->forward(x)));                   // [B, w, H/2, W/2]
  if (options.max_pool()) x = max_pool_3x3_stride2(x);                    // [B, w, H/4, W/4]
  return stages_->forward(x);                                             // [B, 8w, H/32, W/32]
}

torch::Tensor VisionStemImpl::forward(const torch::Tensor& images) {
  auto f = proj_->forward(features(images));                              // [B, D, h, w]
  const int64_t b = f.size(0), d = f.size(1), h = f.size(2), w = f.size(3);
  auto kv = f.flatten(2).transpose(1, 2);                                 // [B, h w, D]
  kv = kv + sincos_2d(h, w, d).to(kv.device(), /*non_blocking=*/true).unsqueeze(0);  // no wait for a GPU stream
  auto q = queries_.unsqueeze(0).expand({b, options.tokens(), d});        // [B, T, D]
  auto tokens = q + attn_->forward(normed(norm_q_, q), normed(norm_kv_, kv));
  return tokens + fc2_->forward(torch::gelu(fc1_->forward(normed(norm_mlp_, tokens))));  // [B, T, D]
}

}  // namespace egowam::model
