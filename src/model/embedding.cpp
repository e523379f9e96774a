#include "egowam/model/embedding.h"

#include <cmath>

namespace egowam::model {

torch::Tensor timestep_embedding(const torch::Tensor& t, int64_t dim, double max_period) {
  const int64_t half = dim / 2;
  auto freqs = torch::exp(-std::log(max_period) *
                          torch::arange(half, t.options().dtype(torch::kFloat)) / static_cast<double>(half));  // [half]
  auto args = (t.to(torch::kFloat) * 1000.0).unsqueeze(-1) * freqs.unsqueeze(0);  // [B, half]
  auto emb = torch::cat({torch::cos(args), torch::sin(args)}, -1);                 // [B, 2 half]
  if (dim % 2 == 1) emb = torch::cat({emb, torch::zeros_like(emb.narrow(-1, 0, 1))}, -1);
  return emb;
}

torch::Tensor fourier_features(const torch::Tensor& x, int64_t frequencies) {
  std::vector<torch::Tensor> parts{x};
  for (int64_t i = 0; i < frequencies; ++i) {
    auto scaled = x * (M_PI * std::pow(2.0, static_cast<double>(i)));
    parts.push_back(torch::sin(scaled));
    parts.push_back(torch::cos(scaled));
  }
  return torch::cat(parts, -1);
}

torch::Tensor sincos_2d(int64_t h, int64_t w, int64_t dim) {
  TORCH_CHECK(dim % 4 == 0, "sincos_2d needs a width divisible by 4, got ", dim);
  const int64_t quarter = dim / 4;
  auto omega = 1.0 / torch::pow(10000.0, torch::arange(quarter, torch::kFloat) / static_cast<double>(quarter));
  auto ys = torch::arange(h, torch::kFloat).repeat_interleave(w);  // [h w]
  auto xs = torch::arange(w, torch::kFloat).repeat({h});           // [h w]
  auto ay = ys.unsqueeze(1) * omega.unsqueeze(0);                  // [h w, quarter]
  auto ax = xs.unsqueeze(1) * omega.unsqueeze(0);
  return torch::cat({torch::sin(ay), torch::cos(ay), torch::sin(ax), torch::cos(ax)}, 1);  // [h w, dim]
}

TimeEmbedderImpl::TimeEmbedderImpl(int64_t width, int64_t frequency_dim) : frequency_dim_(frequency_dim) {
  fc1_ = register_module("fc1", Dense(frequency_dim, width));
  fc2_ = register_module("fc2", Dense(width, width));
}

torch::Tensor TimeEmbedderImpl::forward(const torch::Tensor& t) {
  return fc2_->forward(torch::silu(fc1_->forward(timestep_embedding(t, frequency_dim_))));
}

}  // namespace egowam::model
