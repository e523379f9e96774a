#include "egowam/targets/pixel_vae.h"

#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/io/safetensors.h"
#include "egowam/io/state_dict.h"

namespace egowam::targets {
namespace {

torch::nn::Conv2d conv3(int64_t in, int64_t out, int64_t stride = 1, bool bias = true) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).stride(stride).padding(1).bias(bias));
}

int64_t groups_for(int64_t channels) {
  for (int64_t g : {8, 4, 2}) if (channels % g == 0) return g;
  return 1;
}

// Pre-activation residual block: GN-SiLU-conv twice, 1x1 skip when widths differ.
class ResBlockImpl : public torch::nn::Module {
 public:
  ResBlockImpl(int64_t in, int64_t out) {
    norm1 = register_module("norm1", torch::nn::GroupNorm(groups_for(in), in));
    conv1 = register_module("conv1", conv3(in, out));
    norm2 = register_module("norm2", torch::nn::GroupNorm(groups_for(out), out));
    conv2 = register_module("conv2", conv3(out, out));
    if (in != out) skip = register_module("skip", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 1)));
  }
  torch::Tensor forward(const torch::Tensor& x) {  // [B, in, H, W] -> [B, out, H, W]
    auto h = conv1(torch::silu(norm1(x)));
    h = conv2(torch::silu(norm2(h)));
    return (skip ? skip(x) : x) + h;
  }
  torch::nn::GroupNorm norm1 = nullptr, norm2 = nullptr;
  torch::nn::Conv2d conv1 = nullptr, conv2 = nullptr, skip = nullptr;
};
TORCH_MODULE(ResBlock);

class SiluImpl : public torch::nn::Module {
 public:
  torch::Tensor forward(const torch::Tensor& x) { return torch::silu(x); }
};
TORCH_MODULE(Silu);

}  // namespace

PixelVaeImpl::PixelVaeImpl(const PixelVaeOptions& opt) : options(opt) {
  const int64_t b = opt.base_channels();
  TORCH_CHECK(b > 0 && opt.latent_channels() > 0, "PixelVae: channels must be positive");
  const std::vector<int64_t> c = {b, 2 * b, 4 * b, 4 * b};
  encoder_ = torch::nn::Sequential();
  encoder_->push_back(conv3(3, c[0]));
  for (int i = 0; i < 3; ++i) {
    encoder_->push_back(ResBlock(c[i], c[i]));
    encoder_->push_back(conv3(c[i], c[i + 1], /*stride=*/2));  // halves H and W
  }
  encoder_->push_back(ResBlock(c[3], c[3]));
  encoder_->push_back(torch::nn::GroupNorm(groups_for(c[3]), c[3]));
  encoder_->push_back(Silu());
  encoder_->push_back(conv3(c[3], 2 * opt.latent_channels()));
  decoder_ = torch::nn::Sequential();
  decoder_->push_back(conv3(opt.latent_channels(), c[3]));
  decoder_->push_back(ResBlock(c[3], c[3]));
  for (int i = 2; i >= 0; --i) {
    decoder_->push_back(torch::nn::Upsample(
        torch::nn::UpsampleOptions().scale_factor(std::vector<double>{2.0, 2.0}).mode(torch::kNearest)));
    decoder_->push_back(conv3(c[i + 1], c[i]));
    decoder_->push_back(ResBlock(c[i], c[i]));
  }
  decoder_->push_back(torch::nn::GroupNorm(groups_for(c[0]), c[0]));
  decoder_->push_back(Silu());
  decoder_->push_back(conv3(c[0], 3));
  register_module("encoder", encoder_);
  register_module("decoder", decoder_);
}

std::pair<torch::Tensor, torch::Tensor> PixelVaeImpl::encode(const torch::Tensor& images) {
  TORCH_CHECK(images.dim() == 4 && images.size(1) == 3 && images.size(2) % 8 == 0 && images.size(3) % 8 == 0,
              "PixelVae expects [B, 3, H, W] with H, W multiples of 8, got ", images.sizes());
  auto moments = encoder_->forward(images);  // [B, 2C, H/8, W/8]
  auto parts = moments.chunk(2, 1);
  return {parts[0], parts[1].clamp(-30.0, 20.0)};
}

torch::Tensor PixelVaeImpl::decode(const torch::Tensor& latents) { return decoder_->forward(latents); }

VaeLoss vae_loss(PixelVae& vae, const torch::Tensor& images, double kl_weight) {
  auto [mean, logvar] = vae->encode(images);                     // [B, C, h, w] each
  auto z = mean + torch::exp(0.5 * logvar) * torch::randn_like(mean);
  auto recon = vae->decode(z);                                    // [B, 3, H, W]
  VaeLoss loss;
  loss.reconstruction = torch::mse_loss(recon, images);
  loss.kl = 0.5 * (mean.pow(2) + logvar.exp() - 1.0 - logvar).mean();
  loss.total = loss.reconstruction + kl_weight * loss.kl;
  return loss;
}

std::map<std::string, std::string> vae_metadata(const PixelVaeOptions& o) {
  return {{"kind", "egowam-pixel-vae"},
          {"base_channels", std::to_string(o.base_channels())},
          {"latent_channels", std::to_string(o.latent_channels())},
          {"downsample", "8"},
          {"input_range", "[-1, 1]"}};
}

void load_state_strict(torch::nn::Module& module, const std::map<std::string, torch::Tensor>& state,
                       const std::string& source) {
  io::LoadStateOptions options;
  options.strict = true;
  io::load_state(module, state, source, options);
}


PixelVae load_pixel_vae(const std::string& path) {
  std::map<std::string, std::string> meta;
  auto state = io::load_safetensors(path, &meta);
  if (meta["kind"] != "egowam-pixel-vae")
    fail(path, ": metadata kind = '", meta["kind"], "', expected 'egowam-pixel-vae' (written by egowam pretrain-vae)");
  PixelVaeOptions opt;
  try {
    opt.base_channels(std::stoll(meta.at("base_channels"))).latent_channels(std::stoll(meta.at("latent_channels")));
  } catch (const std::exception&) {
    fail(path, ": metadata base_channels/latent_channels missing or not integers");
  }
  PixelVae vae(opt);
  load_state_strict(*vae, state, path);
  vae->eval();
  return vae;
}

// ---- TAEHV-style tiny autoencoder ----
namespace {

class ClampImpl : public torch::nn::Module {
 public:
  torch::Tensor forward(const torch::Tensor& x) { return torch::tanh(x / 3.0) * 3.0; }
};
TORCH_MODULE(Clamp);

// Pools `stride` consecutive frames into one with a 1x1 conv over their stacked channels.
class TPoolImpl : public torch::nn::Module {
 public:
  TPoolImpl(int64_t channels, int64_t stride) : stride(stride) {
    conv = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(channels * stride, channels, 1).bias(false)));
  }
  torch::Tensor forward(const torch::Tensor& x) {  // [N*T, C, H, W] -> [N*T/stride, C, H, W]
    return conv(x.reshape({-1, stride * x.size(1), x.size(2), x.size(3)}));
  }
  int64_t stride;
  torch::nn::Conv2d conv = nullptr;
};
TORCH_MODULE(TPool);

// Expands each frame into `stride` frames with a 1x1 conv.
class TGrowImpl : public torch::nn::Module {
 public:
  TGrowImpl(int64_t channels, int64_t stride) : stride(stride) {
    conv = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(channels, channels * stride, 1).bias(false)));
  }
  torch::Tensor forward(const torch::Tensor& x) {  // [N*T, C, H, W] -> [N*T*stride, C, H, W]
    return conv(x).reshape({-1, x.size(1), x.size(2), x.size(3)});
  }
  int64_t stride;
  torch::nn::Conv2d conv = nullptr;
};
TORCH_MODULE(TGrow);

// Residual block over [x_t, x_{t-1}] (zeros before the first frame).
class MemBlockImpl : public torch::nn::Module {
 public:
  MemBlockImpl(int64_t in, int64_t out) {
    conv = register_module("conv", torch::nn::Sequential(conv3(2 * in, out), torch::nn::ReLU(), conv3(out, out),
                                                         torch::nn::ReLU(), conv3(out, out)));
    if (in != out) skip = register_module("skip", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 1).bias(false)));
  }
  torch::Tensor forward(const torch::Tensor& x, int64_t N) {  // [N*T, C, H, W]
    const int64_t T = x.size(0) / N;
    auto seq = x.view({N, T, x.size(1), x.size(2), x.size(3)});
    auto past = torch::cat({torch::zeros_like(seq.slice(1, 0, 1)), seq.slice(1, 0, T - 1)}, 1).view_as(x);
    return torch::relu(conv->forward(torch::cat({x, past}, 1)) + (skip ? skip(x) : x));
  }
  torch::nn::Sequential conv = nullptr;
  torch::nn::Conv2d skip = nullptr;
};
TORCH_MODULE(MemBlock);

}  // namespace

TaehvImpl::TaehvImpl(const TaehvOptions& opt) : options(opt) {
  const int64_t w = opt.width(), C = opt.latent_channels();
  const auto& d = opt.decoder_widths();
  TORCH_CHECK(d.size() == 4, "TAEHV needs 4 decoder widths, got ", d.size());
  encoder_ = torch::nn::ModuleList();
  encoder_->push_back(conv3(3, w));
  encoder_->push_back(torch::nn::ReLU());
  for (int64_t stride : {2, 2, 1}) {
    encoder_->push_back(TPool(w, stride));
    encoder_->push_back(conv3(w, w, 2, /*bias=*/false));
    for (int k = 0; k < 3; ++k) encoder_->push_back(MemBlock(w, w));
  }
  encoder_->push_back(conv3(w, C));
  decoder_ = torch::nn::ModuleList();
  decoder_->push_back(Clamp());
  decoder_->push_back(conv3(C, d[0]));
  decoder_->push_back(torch::nn::ReLU());
  const int64_t time_strides[3] = {1, 2, 2};
  for (int s = 0; s < 3; ++s) {
    for (int k = 0; k < 3; ++k) decoder_->push_back(MemBlock(d[s], d[s]));
    decoder_->push_back(torch::nn::Upsample(
        torch::nn::UpsampleOptions().scale_factor(std::vector<double>{2.0, 2.0}).mode(torch::kNearest)));
    decoder_->push_back(TGrow(d[s], time_strides[s]));
    decoder_->push_back(conv3(d[s], d[s + 1], 1, /*bias=*/false));
  }
  decoder_->push_back(torch::nn::ReLU());
  decoder_->push_back(conv3(d[3], 3));
  register_module("encoder", encoder_);
  register_module("decoder", decoder_);
}

torch::Tensor TaehvImpl::run(torch::nn::ModuleList& stack, torch::Tensor x, int64_t N) {
  for (const auto& m : *stack) {
    if (auto* mem = m->as<MemBlockImpl>()) x = mem->forward(x, N);
    else if (auto* pool = m->as<TPoolImpl>()) x = pool->forward(x);
    else if (auto* grow = m->as<TGrowImpl>()) x = grow->forward(x);
    else if (auto* clamp = m->as<ClampImpl>()) x = clamp->forward(x);
    else if (auto* conv = m->as<torch::nn::Conv2dImpl>()) x = conv->forward(x);
    else if (auto* relu = m->as<torch::nn::ReLUImpl>()) x = relu->forward(x);
    else if (auto* up = m->as<torch::nn::UpsampleImpl>()) x = up->forward(x);
    else TORCH_INTERNAL_ASSERT(false, "TAEHV: unexpected module ", m->name());
  }
  return x;
}

torch::Tensor TaehvImpl::encode_video(const torch::Tensor& video) {
  TORCH_CHECK(video.dim() == 5 && video.size(2) == 3, "TAEHV expects [N, T, 3, H, W] video, got ", video.sizes());
  TORCH_CHECK(video.size(3) % 8 == 0 && video.size(4) % 8 == 0, "TAEHV needs H, W multiples of 8, got ", video.sizes());
  torch::Tensor v = video;
  // Pad to a multiple of 4 frames by repeating the last frame.
  const int64_t pad = (4 - v.size(1) % 4) % 4;
  if (pad) v = torch::cat({v, v.slice(1, -1).expand({v.size(0), pad, 3, v.size(3), v.size(4)})}, 1);
  const int64_t N = v.size(0);
  auto x = run(encoder_, v.reshape({-1, 3, v.size(3), v.size(4)}), N);  // [N*T/4, C, H/8, W/8]
  return x.view({N, -1, x.size(1), x.size(2), x.size(3)});
}

torch::Tensor TaehvImpl::decode_video(const torch::Tensor& latents) {
  TORCH_CHECK(latents.dim() == 5, "TAEHV expects [N, t, C, h, w] latents, got ", latents.sizes());
  const int64_t N = latents.size(0);
  auto x = run(decoder_, latents.reshape({-1, latents.size(2), latents.size(3), latents.size(4)}), N);
  return x.view({N, -1, 3, x.size(2), x.size(3)}).clamp(0.0, 1.0);  // [N, 4t, 3, 8h, 8w]
}

Taehv load_taehv(const std::string& path) {
  auto state = io::load_safetensors(path);
  auto need = [&](const std::string& key, int64_t dim) -> int64_t {
    auto it = state.find(key);
    if (it == state.end()) fail(path, ": TAEHV weights lack key '", key, "'");
    check(it->second.dim() == 4, path, ": TAEHV weight '", key, "' has shape ", format_shape(it->second.sizes().vec()));
    return it->second.size(dim);
  };
  TaehvOptions opt;
  opt.width(need("encoder.0.weight", 0)).latent_channels(need("encoder.17.weight", 0));
  opt.decoder_widths({need("decoder.1.weight", 0), need("decoder.8.weight", 0), need("decoder.14.weight", 0),
                      need("decoder.20.weight", 0)});
  Taehv model(opt);
  load_state_strict(*model, state, path);
  model->eval();
  return model;
}

}  // namespace egowam::targets
