#include "egowam/model/world_heads/world_head.h"

namespace egowam::model {

std::tuple<torch::Tensor, torch::Tensor, torch::Tensor> linear_path(const torch::Tensor& target,
                                                                   const torch::Tensor& seeds) {
  const int64_t b = target.size(0);
  torch::Tensor tau, eps;
  if (seeds.defined()) {
    TORCH_CHECK(seeds.dim() == 1 && seeds.size(0) == b, "world draw seeds must be [", b, "], got ", seeds.sizes());
    auto cpu_seeds = seeds.to(torch::kCPU, torch::kInt64).contiguous();
    const int64_t* s = cpu_seeds.data_ptr<int64_t>();
    auto sample_shape = target.sizes().slice(1).vec();
    auto cpu = torch::TensorOptions().dtype(torch::kFloat32);
    std::vector<torch::Tensor> taus, epss;
    for (int64_t i = 0; i < b; ++i) {
      auto gen = at::make_generator<at::CPUGeneratorImpl>(static_cast<uint64_t>(s[i]));
      taus.push_back(torch::rand({1}, gen, cpu));
      epss.push_back(torch::randn(sample_shape, gen, cpu));
    }
    // Non-blocking: a copy from pageable memory is staged before it returns, and a GPU stream
    // is not waited for in the middle of the forward.
    tau = torch::cat(taus).to(target.options(), /*non_blocking=*/true);  // [B]
    eps = torch::stack(epss).to(target.options(), /*non_blocking=*/true);
  } else {
    tau = torch::rand({b}, target.options());  // [B]
    eps = torch::randn_like(target);
  }
  std::vector<int64_t> shape(static_cast<size_t>(target.dim()), 1);
  shape[0] = b;
  auto t = tau.view(shape);
  return {tau, eps, (1 - t) * eps + t * target};
}

torch::Tensor sample_noise_prediction(const std::function<torch::Tensor(const torch::Tensor&, const torch::Tensor&)>& predict_eps,
                                      const torch::Tensor& noise, int64_t steps) {
  TORCH_CHECK(steps > 0, "world sampler needs at least one step, got ", steps);
  std::vector<int64_t> shape(static_cast<size_t>(noise.dim()), 1);
  shape[0] = noise.size(0);
  auto x = noise;  // tau = 0
  for (int64_t i = 0; i < steps; ++i) {
    const double tau = static_cast<double>(i) / static_cast<double>(steps);
    const double next = static_cast<double>(i + 1) / static_cast<double>(steps);
    auto eps_hat = predict_eps(x, torch::full({x.size(0)}, tau, x.options()));
    // At tau = 0 the input carries no target signal: the clean estimate uses tau >= 1/steps.
    auto s_hat = (x - (1 - tau) * eps_hat) / std::max(tau, 1.0 / static_cast<double>(steps));
    x = (1 - next) * eps_hat + next * s_hat;
  }
  return x;
}

}  // namespace egowam::model
