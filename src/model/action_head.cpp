#include "egowam/model/action_head.h"
#include "egowam/model/norm.h"

namespace egowam::model {

namespace {
// tau from u ~ U(0, 1): the inverse CDF of Beta(1.5, 1), scaled to [tau_min, 1].
torch::Tensor beta_tau(const torch::Tensor& u, double tau_min) {
  auto beta = torch::pow(u, 1.0 / 1.5);          // [n] ~ Beta(1.5, 1)
  return tau_min + (1.0 - tau_min) * beta;       // [n] in [tau_min, 1]
}
}  // namespace

torch::Tensor sample_beta_tau(int64_t n, double tau_min, const torch::TensorOptions& options) {
  return beta_tau(torch::rand({n}, options), tau_min);  // u: [n] ~ U(0, 1)
}

ActionHeadImpl::ActionHeadImpl(const ActionHeadOptions& options_) : options(options_) {
  const int64_t d = options.width();
  in_ = register_module("in", Dense(options.action_dim(), d));
  time_ = register_module("time", TimeEmbedder(d));
  pos_ = register_parameter("pos", torch::randn({options.chunk(), d}) * 0.02);
  blocks_ = torch::nn::ModuleList();
  for (int64_t i = 0; i < options.depth(); ++i)
    blocks_->push_back(Block(BlockOptions(d, options.heads())
                                 .mlp_ratio(options.mlp_ratio())
                                 .context_width(options.context_width())));
  register_module("blocks", blocks_);
  norm_ = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}).eps(1e-6)));
  out_ = register_module("out", Dense(d, options.action_dim()));
}

torch::Tensor ActionHeadImpl::forward(const torch::Tensor& x_tau, const torch::Tensor& tau,
                                      const torch::Tensor& context) {
  TORCH_CHECK(x_tau.dim() == 3 && x_tau.size(1) == options.chunk() && x_tau.size(2) == options.action_dim(),
              "action head expects [B, ", options.chunk(), ", ", options.action_dim(), "] chunks, got ",
              x_tau.sizes());
  TORCH_CHECK(tau.dim() == 1 && tau.size(0) == x_tau.size(0), "action head expects tau [B], got ", tau.sizes());
  return forward(x_tau, tau, keys_values(context));
}

std::vector<KeysValues> ActionHeadImpl::keys_values(const torch::Tensor& context) {
  std::vector<KeysValues> kv;
  for (const auto& block : *blocks_) kv.push_back(block->as<Block>()->keys_values(context));
  return kv;
}

torch::Tensor ActionHeadImpl::forward(const torch::Tensor& x_tau, const torch::Tensor& tau,
                                      const std::vector<KeysValues>& context) {
  TORCH_CHECK(context.size() == blocks_->size(), "action head has ", blocks_->size(), " blocks, given keys and values for ",
              context.size());
  // Tokens: projected chunk + step position + tau embedding along the hidden dimension.
  auto x = in_->forward(x_tau) + pos_.unsqueeze(0) + time_->forward(tau).unsqueeze(1);  // [B, k, D]
  for (size_t i = 0; i < context.size(); ++i) x = blocks_[i]->as<Block>()->forward(x, context[i]);
  return out_->forward(normed(norm_, x));  // [B, k, d_a]
}

torch::Tensor ActionHeadImpl::loss(const torch::Tensor& actions, const torch::Tensor& context,
                                   const torch::Tensor& mask, const torch::Tensor& u, const torch::Tensor& noise) {
  const int64_t b = actions.size(0);
  TORCH_CHECK(!u.defined() || (u.dim() == 1 && u.size(0) == b), "flow-matching draws u must be [", b, "], got ",
              u.sizes());
  TORCH_CHECK(!noise.defined() || noise.sizes() == actions.sizes(), "flow-matching noise must be ", actions.sizes(),
              ", got ", noise.sizes());
  auto tau = u.defined() ? beta_tau(u.to(actions.dtype()), options.tau_min())
                         : sample_beta_tau(b, options.tau_min(), actions.options());  // [B]
  auto eps = noise.defined() ? noise.to(actions.dtype()) : torch::randn_like(actions);  // [B, k, d_a]
  auto t = tau.view({b, 1, 1});
  auto x_tau = t * eps + (1 - t) * actions;                               // [B, k, d_a]
  auto v = forward(x_tau, tau, context);
  auto err = (v - (eps - actions)).pow(2);                                // [B, k, d_a]
  if (mask.defined()) {
    TORCH_CHECK(mask.dim() == 2 && mask.size(0) == b && mask.size(1) == actions.size(2),
                "action mask must be [B, d_a] = [", b, ", ", actions.size(2), "], got ", mask.sizes());
    err = err * mask.to(err.dtype()).unsqueeze(1);
  }
  return err.mean({1, 2});                                                // [B]
}

torch::Tensor ActionHeadImpl::sample(const torch::Tensor& context, const torch::Tensor& noise, int64_t steps) {
  TORCH_CHECK(steps > 0, "action head needs at least one Euler step, got ", steps);
  auto x = noise;  // [B, k, d_a] at tau = 1
  const auto kv = keys_values(context);  // the context is the same at every step
  const double dt = 1.0 / static_cast<double>(steps);
  for (int64_t i = 0; i < steps; ++i) {
    const double tau = 1.0 - static_cast<double>(i) * dt;
    auto tau_b = torch::full({x.size(0)}, tau, x.options());
    x = x - dt * forward(x, tau_b, kv);
  }
  return x;  // [B, k, d_a] at tau = 0
}

}  // namespace egowam::model
