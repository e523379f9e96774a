#include "egowam/model/block.h"
#include "egowam/model/draws.h"
#include "egowam/model/norm.h"

namespace egowam::model {
namespace {

// Broadcast a per-sample [B, D] modulation over tokens; leave a per-token [B, N, D] one.
torch::Tensor per_token(const torch::Tensor& m) { return m.dim() == 2 ? m.unsqueeze(1) : m; }

}  // namespace

torch::Tensor modulate(const torch::Tensor& x_normed, const torch::Tensor& shift, const torch::Tensor& scale) {
  return x_normed * (1 + per_token(scale)) + per_token(shift);
}

BlockImpl::BlockImpl(const BlockOptions& options_) : options(options_) {
  const int64_t d = options.width();
  const bool adaln = options.cond_width() > 0;
  auto norm = [&] { return torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}).elementwise_affine(!adaln).eps(1e-6)); };
  norm1_ = register_module("norm1", norm());
  self_attn_ = register_module("self_attn", Attention(AttentionOptions(d, options.heads())));
  if (options.context_width() > 0) {
    norm_cross_ = register_module(
        "norm_cross", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}).eps(1e-6)));
    cross_attn_ = register_module(
        "cross_attn", Attention(AttentionOptions(d, options.heads()).context_width(options.context_width())));
  }
  norm2_ = register_module("norm2", norm());
  const auto hidden = static_cast<int64_t>(options.mlp_ratio() * static_cast<double>(d));
  fc1_ = register_module("fc1", Dense(d, hidden));
  fc2_ = register_module("fc2", Dense(hidden, d));
  if (adaln) {
    // adaLN-Zero: shift/scale/gate for attention and MLP, zero so each block starts as identity.
    modulation_ = register_module("modulation", Dense(options.cond_width(), 6 * d));
    torch::NoGradGuard no_grad;
    modulation_->weight.zero_();
    modulation_->bias.zero_();
  }
}

torch::Tensor BlockImpl::forward(const torch::Tensor& x, const torch::Tensor& context, const torch::Tensor& cond,
                                 const torch::Tensor& seeds) {
  if (!cross_attn_) return run(x, {}, cond, seeds);
  return run(x, [&](const torch::Tensor& t) { return cross_attn_->forward(t, context); }, cond, seeds);
}

torch::Tensor BlockImpl::forward(const torch::Tensor& x, const KeysValues& context, const torch::Tensor& cond,
                                 const torch::Tensor& seeds) {
  TORCH_CHECK(cross_attn_, "cross-attention keys and values given to a block without cross-attention");
  return run(x, [&](const torch::Tensor& t) { return cross_attn_->forward(t, context); }, cond, seeds);
}

KeysValues BlockImpl::keys_values(const torch::Tensor& context) {
  TORCH_CHECK(cross_attn_, "keys_values of a block without cross-attention");
  return cross_attn_->keys_values(context);
}

torch::Tensor BlockImpl::run(const torch::Tensor& x_in, const std::function<torch::Tensor(const torch::Tensor&)>& cross,
                             const torch::Tensor& cond, const torch::Tensor& seeds) {
  auto x = x_in;  // [B, N, D]
  // Each draw its own site: attention, cross-attention, MLP (dropout), then their drop-paths.
  enum Site : uint64_t { kAttention, kCross, kMlp };
  const uint64_t base = options.draw_site() * kSitesPerBlock;
  auto dropout = [&](const torch::Tensor& t, Site site) {
    return sample_dropout(t, options.dropout(), is_training(), seeds, base + site);
  };
  auto drop_path = [&](const torch::Tensor& t, Site site) {
    return sample_drop_path(t, options.drop_path(), is_training(), seeds, base + 3 + site);
  };
  auto mlp = [&](const torch::Tensor& t) { return fc2_->forward(dropout(torch::gelu(fc1_->forward(t)), kMlp)); };
  if (modulation_) {
    TORCH_CHECK(cond.defined(), "adaLN block needs a conditioning tensor");
    auto mods = modulation_->forward(torch::silu(cond)).chunk(6, -1);  // 6 x [B, (N,) D]
    auto attended = self_attn_->forward(modulate(normed(norm1_, x), mods[0], mods[1]));
    x = x + drop_path(per_token(mods[2]) * dropout(attended, kAttention), kAttention);
    if (cross) x = x + drop_path(dropout(cross(normed(norm_cross_, x)), kCross), kCross);
    x = x + drop_path(per_token(mods[5]) * mlp(modulate(normed(norm2_, x), mods[3], mods[4])), kMlp);
    return x;
  }
  x = x + drop_path(dropout(self_attn_->forward(normed(norm1_, x)), kAttention), kAttention);
  if (cross) x = x + drop_path(dropout(cross(normed(norm_cross_, x)), kCross), kCross);
  x = x + drop_path(mlp(normed(norm2_, x)), kMlp);
  return x;
}

}  // namespace egowam::model
