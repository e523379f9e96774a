#include "egowam/model/flat_adamw.h"

#include <cmath>
#include <sstream>
#include <string>
#include <type_traits>

#include "egowam/core/error.h"

namespace egowam::model {
namespace {

// The optimiser's state map is keyed by the parameter's TensorImpl: as a string in LibTorch 1.13,
// as the pointer itself in later versions.
template <class Map>
typename Map::key_type state_key(const Map&, const torch::Tensor& p) {
  if constexpr (std::is_same_v<typename Map::key_type, std::string>) {
    std::ostringstream key;  // as 1.13's c10::guts::to_string of a pointer (2.x moved that helper)
    key << p.unsafeGetTensorImpl();
    return key.str();
  } else {
    return static_cast<typename Map::key_type>(p.unsafeGetTensorImpl());
  }
}

torch::optim::AdamWOptions& group_options(torch::optim::AdamW& optimizer) {
  return static_cast<torch::optim::AdamWOptions&>(optimizer.param_groups().front().options());
}

}  // namespace

FlatAdamW::FlatAdamW(torch::optim::AdamW& optimizer) : optimizer_(optimizer) {
  check(optimizer.param_groups().size() == 1, "FlatAdamW: ", optimizer.param_groups().size(),
        " parameter groups (one is supported)");
  check(!group_options(optimizer).amsgrad(), "FlatAdamW: amsgrad is not supported");
}

void FlatAdamW::zero_grad() {
  if (bound_) {
    grad_.zero_();
    return;
  }
  for (auto& p : optimizer_.param_groups().front().params())
    if (p.mutable_grad().defined()) p.mutable_grad().detach_().zero_();
}

void FlatAdamW::bind() {
  auto& params = optimizer_.param_groups().front().params();
  if (bound_) {
    for (const auto& p : untrained_)
      check(!p.grad().defined(), "FlatAdamW: a parameter of shape ", p.sizes(),
            " received a gradient after the first step; the trained parameters are fixed at the first backward");
    return;
  }
  int64_t total = 0;
  for (const auto& p : params) {
    if (!p.grad().defined()) {
      untrained_.push_back(p);
      continue;
    }
    check(p.scalar_type() == torch::kFloat && p.is_contiguous(), "FlatAdamW: parameters must be contiguous float32 (",
          p.sizes(), " is ", p.scalar_type(), ")");
    if (!trained_.empty())
      check(p.device() == trained_.front().device(), "FlatAdamW: parameters on ", trained_.front().device(), " and ",
            p.device());
    trained_.push_back(p);
    total += p.numel();
  }
  check(!trained_.empty(), "FlatAdamW: no parameter has a gradient");
  const auto options = trained_.front().options().requires_grad(false);
  param_ = torch::empty({total}, options);
  grad_ = torch::empty({total}, options);
  exp_avg_ = torch::zeros({total}, options);
  exp_avg_sq_ = torch::zeros({total}, options);
  denom_ = torch::empty({total}, options);

  auto& state = optimizer_.state();
  torch::NoGradGuard no_grad;
  int64_t offset = 0, restored = 0;
  for (auto& p : trained_) {
    const int64_t n = p.numel();
    auto view = [&](torch::Tensor& flat) { return flat.narrow(0, offset, n).view(p.sizes()); };
    view(param_).copy_(p.detach());
    view(grad_).copy_(p.grad());
    p.set_data(view(param_));
    p.mutable_grad() = view(grad_);
    auto found = state.find(state_key(state, p));
    if (found != state.end()) {
      auto& s = static_cast<torch::optim::AdamWParamState&>(*found->second);
      check(restored == 0 || s.step() == step_, "FlatAdamW: restored optimiser state has steps ", step_, " and ",
            s.step());
      step_ = s.step();
      view(exp_avg_).copy_(s.exp_avg());
      view(exp_avg_sq_).copy_(s.exp_avg_sq());
      ++restored;
    } else {
      state[state_key(state, p)] = std::make_unique<torch::optim::AdamWParamState>();
    }
    auto& s = static_cast<torch::optim::AdamWParamState&>(*state[state_key(state, p)]);
    states_.push_back(&s);
    s.exp_avg(view(exp_avg_));
    s.exp_avg_sq(view(exp_avg_sq_));
    offset += n;
  }
  check(restored == 0 || restored == static_cast<int64_t>(trained_.size()), "FlatAdamW: optimiser state for ",
        restored, " of ", trained_.size(), " trained parameters");
  bound_ = true;
}

double FlatAdamW::clip_grad_norm(double max_norm) {
  check(bound_, "FlatAdamW: clip_grad_norm before bind()");
  torch::NoGradGuard no_grad;
  const double norm = grad_.norm().item<double>();
  if (max_norm > 0) {
    const double coef = max_norm / (norm + 1e-6);
    if (coef < 1) grad_.mul_(coef);
  }
  return norm;
}

void FlatAdamW::step() {
  check(bound_, "FlatAdamW: step before bind()");
  torch::NoGradGuard no_grad;
  const auto& o = group_options(optimizer_);
  const double beta1 = std::get<0>(o.betas()), beta2 = std::get<1>(o.betas());
  ++step_;
  for (auto* s : states_) s->step(step_);
  const double bias1 = 1 - std::pow(beta1, static_cast<double>(step_));
  const double bias2 = 1 - std::pow(beta2, static_cast<double>(step_));
  // torch's order: decoupled decay, the moments, then p -= lr / bias1 * m / (sqrt(v / bias2) + eps).
  param_.mul_(1 - o.lr() * o.weight_decay());
  exp_avg_.mul_(beta1).add_(grad_, 1 - beta1);
  exp_avg_sq_.mul_(beta2).addcmul_(grad_, grad_, 1 - beta2);
  torch::sqrt_out(denom_, exp_avg_sq_);
  denom_.div_(std::sqrt(bias2)).add_(o.eps());
  param_.addcdiv_(exp_avg_, denom_, -o.lr() / bias1);
}

}  // namespace egowam::model
