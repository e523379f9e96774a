#pragma once
// Vision stem (HPT): a ResNet-18 layout with GroupNorm (stem conv 7x7/2, max-pool, four
// stages of two basic blocks at widths w, 2w, 4w, 8w, strides 1, 2, 2, 2), whose feature map
// is turned into a fixed number of tokens by learned queries cross-attending to it.
// Optionally the backbone is a DINOv2-architecture ViT loaded from HF-named safetensors
// (targets/vit.h), frozen or fine-tuned: its patch tokens form the feature map instead.
#include <torch/torch.h>

#include <string>

#include "egowam/model/attention.h"
#include "egowam/model/conv.h"
#include "egowam/model/dense.h"
#include "egowam/targets/vit.h"

namespace egowam::model {

/// ResNet's max-pool (3x3, stride 2, padding 1) of x [B, C, H, W]. CPU float tensors go through
/// oneDNN (to_mkldnn / mkldnn_max_pool2d / to_dense, differentiable): LibTorch 1.13's own CPU
/// max_pool2d always computes indices and took 4.8 ms for one 64 x 112 x 112 map against 0.27 ms,
/// and 6.5 against 1.1 ms forward + backward at sim-small's training batch (bench/RESULTS.md,
/// session 15). The same maxima and, ties included, the same gradients.
torch::Tensor max_pool_3x3_stride2(const torch::Tensor& x);

struct VisionStemOptions {
  VisionStemOptions(int64_t base_width, int64_t tokens, int64_t width)
      : base_width_(base_width), tokens_(tokens), width_(width) {}
  /// Channels of the first stage (ResNet-18: 64).
  TORCH_ARG(int64_t, base_width);
  /// Learned queries = output tokens per image.
  TORCH_ARG(int64_t, tokens);
  /// Token width (the trunk's).
  TORCH_ARG(int64_t, width);
  /// GroupNorm groups. Default: 8
  TORCH_ARG(int64_t, groups) = 8;
  /// Heads of the query cross-attention. Default: 4
  TORCH_ARG(int64_t, heads) = 4;
  /// The max-pool after the stem conv (ResNet's). Without it the feature map is H/16 x W/16:
  /// a 64 px image keeps a 4x4 map instead of 2x2, for finer localisation. Default: true
  TORCH_ARG(bool, max_pool) = true;
  /// Stride of the last stage: 1 keeps its input's map, so with the max-pool a 64 px image still
  /// gives a 4x4 map while the first three stages run at a quarter of the positions. Default: 2
  TORCH_ARG(int64_t, last_stride) = 2;
  /// "resnet" or "dino" (the ViT in `dino_weights`). Default: resnet
  TORCH_ARG(std::string, encoder) = "resnet";
  /// HF-named DINOv2 safetensors for encoder "dino".
  TORCH_ARG(std::string, dino_weights) = "";
  /// Attention heads of that ViT when its metadata lacks num_attention_heads. Default: 6
  TORCH_ARG(int64_t, dino_heads) = 6;
  /// Keep the ViT frozen (no gradient; only the projection and queries train). Default: true
  TORCH_ARG(bool, freeze) = true;
};

class VisionStemImpl : public torch::nn::Module {
 public:
  explicit VisionStemImpl(const VisionStemOptions& options);
  /// images [B, 3, H, W] RGB in [0, 1] -> tokens [B, tokens, width].
  torch::Tensor forward(const torch::Tensor& images);
  /// The backbone's feature map: ResNet [B, 3, H, W] -> [B, 8 base_width, H/32, W/32]
  /// (H/16, W/16 without the max-pool); ViT -> [B, D_vit, H/patch, W/patch].
  torch::Tensor features(const torch::Tensor& images);
  VisionStemOptions options;

 private:
  Conv conv1_ = nullptr, proj_ = nullptr;
  torch::nn::GroupNorm norm1_ = nullptr;
  torch::nn::Sequential stages_ = nullptr;
  torch::Tensor queries_;  // [tokens, width]
  torch::nn::LayerNorm norm_q_ = nullptr, norm_kv_ = nullptr, norm_mlp_ = nullptr;
  Attention attn_ = nullptr;
  Dense fc1_ = nullptr, fc2_ = nullptr;
  torch::Tensor mean_, std_;  // ImageNet normalisation [1, 3, 1, 1]
  targets::Vit vit_ = nullptr;  // encoder "dino"
};
TORCH_MODULE(VisionStem);

}  // namespace egowam::model
