#include "egowam/targets/vit.h"

#include <cmath>

#include "egowam/core/attributes.h"
#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/io/safetensors.h"
#include "egowam/io/state_dict.h"

namespace egowam::targets {
namespace {

EGOWAM_NO_DANGLING const torch::Tensor& need(const std::map<std::string, torch::Tensor>& state,
                                             const std::string& key, const std::string& source) {
  auto it = state.find(key);
  if (it == state.end()) fail(source, ": ViT weights lack key '", key, "'");
  return it->second;
}

}  // namespace

VitBlockImpl::VitBlockImpl(const VitOptions& opt) : options(opt) {
  TORCH_CHECK(opt.dim() % opt.heads() == 0, "ViT dim ", opt.dim(), " is not divisible by heads ", opt.heads());
  const auto ln = torch::nn::LayerNormOptions({opt.dim()}).eps(opt.eps());
  norm1_ = register_module("norm1", torch::nn::LayerNorm(ln));
  norm2_ = register_module("norm2", torch::nn::LayerNorm(ln));
  query_ = register_module("query", torch::nn::Linear(opt.dim(), opt.dim()));
  key_ = register_module("key", torch::nn::Linear(opt.dim(), opt.dim()));
  value_ = register_module("value", torch::nn::Linear(opt.dim(), opt.dim()));
  dense_ = register_module("dense", torch::nn::Linear(opt.dim(), opt.dim()));
  fc1_ = register_module("fc1", torch::nn::Linear(opt.dim(), opt.mlp_dim()));
  fc2_ = register_module("fc2", torch::nn::Linear(opt.mlp_dim(), opt.dim()));
  lambda1_ = register_parameter("lambda1", torch::full({opt.dim()}, opt.layer_scale_init()));
  lambda2_ = register_parameter("lambda2", torch::full({opt.dim()}, opt.layer_scale_init()));
}

torch::Tensor VitBlockImpl::forward(const torch::Tensor& x) {
  const int64_t B = x.size(0), N = x.size(1), H = options.heads(), Dh = options.dim() / H;
  // Multi-head self-attention on the pre-normed tokens.
  auto h = norm1_(x);                                                  // [B, N, D]
  auto q = query_(h).view({B, N, H, Dh}).transpose(1, 2);              // [B, H, N, Dh]
  auto k = key_(h).view({B, N, H, Dh}).transpose(1, 2);                // [B, H, N, Dh]
  auto v = value_(h).view({B, N, H, Dh}).transpose(1, 2);              // [B, H, N, Dh]
  auto scores = torch::matmul(q, k.transpose(-2, -1)) / std::sqrt(static_cast<double>(Dh));  // [B, H, N, N]
  auto context = torch::matmul(torch::softmax(scores, -1), v);         // [B, H, N, Dh]
  context = context.transpose(1, 2).reshape({B, N, options.dim()});    // [B, N, D]
  auto y = x + dense_(context) * lambda1_;                             // [B, N, D]
  // MLP with exact GELU.
  auto m = fc2_(torch::gelu(fc1_(norm2_(y))));                         // [B, N, D]
  return y + m * lambda2_;
}

void VitBlockImpl::hf_parameters(const std::string& p, std::map<std::string, torch::Tensor>& out) {
  auto linear = [&](const std::string& name, torch::nn::Linear& l) {
    out[p + name + ".weight"] = l->weight;
    out[p + name + ".bias"] = l->bias;
  };
  out[p + "norm1.weight"] = norm1_->weight;
  out[p + "norm1.bias"] = norm1_->bias;
  out[p + "norm2.weight"] = norm2_->weight;
  out[p + "norm2.bias"] = norm2_->bias;
  linear("attention.attention.query", query_);
  linear("attention.attention.key", key_);
  linear("attention.attention.value", value_);
  linear("attention.output.dense", dense_);
  out[p + "layer_scale1.lambda1"] = lambda1_;
  out[p + "layer_scale2.lambda1"] = lambda2_;
  linear("mlp.fc1", fc1_);
  linear("mlp.fc2", fc2_);
}

VitImpl::VitImpl(const VitOptions& opt) : options(opt) {
  const int64_t D = opt.dim();
  projection_ = register_module(
      "projection", torch::nn::Conv2d(torch::nn::Conv2dOptions(3, D, opt.patch()).stride(opt.patch())));
  cls_token_ = register_parameter("cls_token", torch::randn({1, 1, D}) * 0.02);
  mask_token_ = register_parameter("mask_token", torch::zeros({1, D}), /*requires_grad=*/false);
  position_embeddings_ =
      register_parameter("position_embeddings", torch::randn({1, 1 + opt.pos_grid() * opt.pos_grid(), D}) * 0.02);
  if (opt.registers() > 0) register_tokens_ = register_parameter("register_tokens", torch::randn({1, opt.registers(), D}) * 0.02);
  blocks_ = register_module("blocks", torch::nn::ModuleList());
  for (int64_t i = 0; i < opt.depth(); ++i) blocks_->push_back(VitBlock(opt));
  layernorm_ = register_module("layernorm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({D}).eps(opt.eps())));
}

torch::Tensor VitImpl::interpolate_pos_encoding(int64_t grid_h, int64_t grid_w) {
  const int64_t G = options.pos_grid(), D = options.dim();
  if (grid_h == G && grid_w == G) return position_embeddings_;
  auto cls_pos = position_embeddings_.slice(1, 0, 1);                               // [1, 1, D]
  auto patch_pos = position_embeddings_.slice(1, 1).reshape({1, G, G, D}).permute({0, 3, 1, 2});  // [1, D, G, G]
  // HF Dinov2: bicubic to the target grid size, align_corners false, computed in float32.
  auto resized = torch::nn::functional::interpolate(
      patch_pos.to(torch::kFloat32), torch::nn::functional::InterpolateFuncOptions()
                                         .size(std::vector<int64_t>{grid_h, grid_w})
                                         .mode(torch::kBicubic)
                                         .align_corners(false));                      // [1, D, gh, gw]
  resized = resized.to(patch_pos.scalar_type()).permute({0, 2, 3, 1}).reshape({1, grid_h * grid_w, D});
  return torch::cat({cls_pos, resized}, 1);                                         // [1, 1 + gh*gw, D]
}

VitOutput VitImpl::forward_features(const torch::Tensor& images) {
  TORCH_CHECK(images.dim() == 4 && images.size(1) == 3, "ViT expects [B, 3, H, W] images, got ", images.sizes());
  TORCH_CHECK(images.size(2) >= options.patch() && images.size(3) >= options.patch(), "ViT input ", images.sizes(),
              " is smaller than one ", options.patch(), " px patch");
  const int64_t B = images.size(0);
  auto patches = projection_(images);                     // [B, D, gh, gw]
  const int64_t gh = patches.size(2), gw = patches.size(3);
  patches = patches.flatten(2).transpose(1, 2);           // [B, gh*gw, D]
  auto tokens = torch::cat({cls_token_.expand({B, 1, options.dim()}), patches}, 1);  // [B, 1 + P, D]
  tokens = tokens + interpolate_pos_encoding(gh, gw);
  const int64_t R = options.registers();
  if (R > 0) {
    tokens = torch::cat({tokens.slice(1, 0, 1), register_tokens_.expand({B, R, options.dim()}), tokens.slice(1, 1)},
                        1);  // [B, 1 + R + P, D]
  }
  for (const auto& block : *blocks_) tokens = block->as<VitBlock>()->forward(tokens);
  tokens = layernorm_(tokens);                            // [B, 1 + R + P, D]
  VitOutput out;
  out.cls = tokens.select(1, 0);
  out.registers = tokens.slice(1, 1, 1 + R);
  out.patches = tokens.slice(1, 1 + R);
  out.grid_h = gh;
  out.grid_w = gw;
  return out;
}

torch::Tensor VitImpl::forward(const torch::Tensor& images) {
  VitOutput o = forward_features(images);
  return torch::cat({o.cls.unsqueeze(1), o.registers, o.patches}, 1);
}

std::map<std::string, torch::Tensor> VitImpl::hf_parameters() {
  std::map<std::string, torch::Tensor> out;
  out["embeddings.cls_token"] = cls_token_;
  out["embeddings.mask_token"] = mask_token_;
  out["embeddings.position_embeddings"] = position_embeddings_;
  if (options.registers() > 0) out["embeddings.register_tokens"] = register_tokens_;
  out["embeddings.patch_embeddings.projection.weight"] = projection_->weight;
  out["embeddings.patch_embeddings.projection.bias"] = projection_->bias;
  for (size_t i = 0; i < blocks_->size(); ++i)
    blocks_[i]->as<VitBlock>()->hf_parameters("encoder.layer." + std::to_string(i) + ".", out);
  out["layernorm.weight"] = layernorm_->weight;
  out["layernorm.bias"] = layernorm_->bias;
  return out;
}

VitOptions vit_options_from_state(const std::map<std::string, torch::Tensor>& state, int64_t heads,
                                  const std::string& source) {
  const auto& proj = need(state, "embeddings.patch_embeddings.projection.weight", source);  // [D, 3, p, p]
  const auto& pos = need(state, "embeddings.position_embeddings", source);                  // [1, 1+G*G, D]
  const auto& fc1 = need(state, "encoder.layer.0.mlp.fc1.weight", source);                  // [mlp, D]
  check(proj.dim() == 4 && proj.size(1) == 3 && proj.size(2) == proj.size(3), source,
        ": embeddings.patch_embeddings.projection.weight has shape ", format_shape(proj.sizes().vec()), ", expected [D, 3, p, p]");
  VitOptions opt;
  opt.dim(proj.size(0)).patch(proj.size(2)).mlp_dim(fc1.size(0)).heads(heads);
  const int64_t positions = pos.size(1) - 1;
  const int64_t G = static_cast<int64_t>(std::llround(std::sqrt(static_cast<double>(positions))));
  check(pos.dim() == 3 && G * G == positions, source, ": embeddings.position_embeddings has shape ", format_shape(pos.sizes().vec()),
        ", expected [1, 1 + G*G, D]");
  opt.pos_grid(G);
  int64_t depth = 0;
  while (state.count("encoder.layer." + std::to_string(depth) + ".norm1.weight")) ++depth;
  opt.depth(depth);
  auto reg = state.find("embeddings.register_tokens");
  opt.registers(reg == state.end() ? 0 : reg->second.size(1));
  check(opt.dim() % heads == 0, source, ": ViT width ", opt.dim(), " is not divisible by ", heads, " heads");
  return opt;
}

void load_vit_state(Vit& model, const std::map<std::string, torch::Tensor>& state, const std::string& source) {
  torch::NoGradGuard no_grad;
  auto params = model->hf_parameters();
  for (auto& [name, param] : params) io::copy_state_tensor(state, name, param, source, "ViT weights");
  std::string unexpected;
  for (const auto& [name, value] : state)
    if (!params.count(name)) unexpected += (unexpected.empty() ? "" : ", ") + name;
  if (!unexpected.empty()) fail(source, ": unexpected ViT weights: ", unexpected.substr(0, 300));
}

Vit load_vit(const std::string& path, int64_t heads) {
  std::map<std::string, std::string> meta;
  auto state = io::load_safetensors(path, &meta);
  // HF checkpoints may carry a "dinov2." or "model." prefix; strip it.
  std::map<std::string, torch::Tensor> stripped;
  for (auto& [name, t] : state) {
    std::string key = name;
    for (const char* prefix : {"dinov2.", "model."})
      if (key.rfind(prefix, 0) == 0) key = key.substr(std::strlen(prefix));
    stripped[key] = t;
  }
  if (meta.count("num_attention_heads")) {
    try {
      heads = std::stoll(meta["num_attention_heads"]);
    } catch (const std::exception&) {
      fail(path, ": metadata num_attention_heads = '", meta["num_attention_heads"], "' is not an integer");
    }
  }
  VitOptions opt = vit_options_from_state(stripped, heads, path);
  if (meta.count("layer_norm_eps")) opt.eps(std::stod(meta["layer_norm_eps"]));
  Vit model(opt);
  load_vit_state(model, stripped, path);
  model->eval();
  return model;
}

std::map<std::string, torch::Tensor> vit_state(Vit& model) {
  std::map<std::string, torch::Tensor> out;
  for (auto& [name, t] : model->hf_parameters()) out[name] = t.detach();
  return out;
}

torch::Tensor normalise_imagenet(const torch::Tensor& rgb_u8) {
  TORCH_CHECK(rgb_u8.dim() == 4 && rgb_u8.size(3) == 3, "expected [B, H, W, 3] uint8 frames, got ", rgb_u8.sizes());
  auto x = rgb_u8.permute({0, 3, 1, 2}).to(torch::kFloat32) / 255.0;  // [B, 3, H, W]
  auto mean = torch::tensor({0.485f, 0.456f, 0.406f}).view({1, 3, 1, 1});
  auto std = torch::tensor({0.229f, 0.224f, 0.225f}).view({1, 3, 1, 1});
  return (x - mean) / std;
}

}  // namespace egowam::targets
