#pragma once
// Pixel targets (paper Sec. 4.2, "Pixel VAE"): a convolutional VAE trained for photometric
// reconstruction with a KL regulariser and 8x spatial downsampling (the reconstruction-
// optimised latent of the paper's pixel baseline), and a TAEHV-style tiny video autoencoder
// loaded from safetensors (the route to Wan-2.1-compatible latents on real data).
#include <torch/torch.h>

#include <map>
#include <string>

namespace egowam::targets {

struct PixelVaeOptions {
  /// Width of the first stage; doubled at each of the 3 downsamplings (capped at 4x). Default: 32.
  TORCH_ARG(int64_t, base_channels) = 32;
  /// Latent channels (Wan 2.1 uses 16). Default: 8.
  TORCH_ARG(int64_t, latent_channels) = 8;
};

/// Encoder: 3 stride-2 stages (8x), residual blocks, GroupNorm + SiLU; outputs mean and
/// log-variance. Decoder mirrors it with nearest upsampling. Images in [-1, 1].
class PixelVaeImpl : public torch::nn::Module {
 public:
  explicit PixelVaeImpl(const PixelVaeOptions& options);
  /// [B, 3, H, W] in [-1, 1] (H, W multiples of 8) -> (mean, logvar), each [B, C, H/8, W/8].
  std::pair<torch::Tensor, torch::Tensor> encode(const torch::Tensor& images);
  /// [B, C, h, w] -> [B, 3, 8h, 8w] in about [-1, 1].
  torch::Tensor decode(const torch::Tensor& latents);
  /// The target latent: the posterior mean of [B, 3, H, W] images in [-1, 1].
  torch::Tensor latent(const torch::Tensor& images) { return encode(images).first; }
  PixelVaeOptions options;

 private:
  torch::nn::Sequential encoder_ = nullptr, decoder_ = nullptr;
};
TORCH_MODULE(PixelVae);

/// Loss terms of one VAE batch.
struct VaeLoss {
  torch::Tensor total, reconstruction, kl;  // scalars
};
/// Reparameterised forward and loss: mean squared error + kl_weight * KL(q || N(0, I))
/// (KL averaged over latent elements).
VaeLoss vae_loss(PixelVae& vae, const torch::Tensor& images, double kl_weight);

/// Options stored in and read from the weights' metadata ("base_channels", "latent_channels").
std::map<std::string, std::string> vae_metadata(const PixelVaeOptions& options);
/// Loads a PixelVae written by pretrain-vae (kind "egowam-pixel-vae" in the metadata).
PixelVae load_pixel_vae(const std::string& safetensors_path);

// ---- TAEHV-style tiny autoencoder ----

struct TaehvOptions {
  /// Latent channels. Default: 16 (Wan 2.1).
  TORCH_ARG(int64_t, latent_channels) = 16;
  /// Encoder width. Default: 64.
  TORCH_ARG(int64_t, width) = 64;
  /// Decoder widths per stage. Default: 256, 128, 64, 64.
  TORCH_ARG(std::vector<int64_t>, decoder_widths) = std::vector<int64_t>{256, 128, 64, 64};
};

/// A TAEHV-style autoencoder: per-frame Conv2d stacks with "memory blocks" (each block sees
/// its input at t and t-1) and 1x1 temporal pooling/growth convs; 8x spatial and 4x temporal
/// compression. Parameters are named by position in `encoder.*` / `decoder.*` Sequentials,
/// as in the published safetensors. Input video [N, T, 3, H, W] in [0, 1], T a multiple of 4.
class TaehvImpl : public torch::nn::Module {
 public:
  explicit TaehvImpl(const TaehvOptions& options);
  /// [N, T, 3, H, W] in [0, 1] -> latents [N, T/4, C, H/8, W/8].
  torch::Tensor encode_video(const torch::Tensor& video);
  /// [N, t, C, h, w] -> [N, 4t, 3, 8h, 8w] in [0, 1].
  torch::Tensor decode_video(const torch::Tensor& latents);
  TaehvOptions options;

 private:
  torch::Tensor run(torch::nn::ModuleList& stack, torch::Tensor x, int64_t N);
  torch::nn::ModuleList encoder_ = nullptr, decoder_ = nullptr;
};
TORCH_MODULE(Taehv);

/// Loads TAEHV weights (encoder.* and decoder.* keys; latent channels and widths inferred).
/// Every parameter must be present with its shape; unexpected keys are an error.
Taehv load_taehv(const std::string& safetensors_path);

/// Copies `state` into `module`'s parameters by name (exact key set, shapes checked);
/// errors name `source` and the key.
void load_state_strict(torch::nn::Module& module, const std::map<std::string, torch::Tensor>& state,
                       const std::string& source);

}  // namespace egowam::targets
