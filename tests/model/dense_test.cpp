#include "egowam/model/dense.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "egowam/model/attention.h"

namespace egowam::model {
namespace {

// Sets the process-wide backend for one test and restores it.
struct BackendScope {
  explicit BackendScope(DenseBackend b) : saved(dense_backend()) { set_dense_backend(b); }
  ~BackendScope() { set_dense_backend(saved); }
  DenseBackend saved;
};

double max_rel(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs().max() / b.abs().max().clamp_min(1e-12)).item<double>();
}

struct Grads {
  torch::Tensor y, dx, dw, db;
};

// y = layer(x) and the gradients of <y, g> for x, weight and bias.
Grads run(Dense& layer, const torch::Tensor& x_in, const torch::Tensor& g) {
  auto x = x_in.detach().clone().requires_grad_();
  for (auto& p : layer->parameters()) p.mutable_grad() = torch::Tensor();
  auto y = layer->forward(x);
  y.backward(g);
  return {y.detach(), x.grad().clone(), layer->weight.grad().clone(),
          layer->bias.defined() ? layer->bias.grad().clone() : torch::Tensor()};
}

TEST(Dense, EveryBackendComputesTorchsLinearForwardAndBackward) {
  torch::manual_seed(0);
  // 2 x 300 rows x 256 x 512: above the oneDNN bound (2^24 multiply-adds) for kAuto.
  for (bool bias : {true, false}) {
    Dense layer(torch::nn::LinearOptions(256, 512).bias(bias));
    auto x = torch::randn({2, 300, 256});
    auto g = torch::randn({2, 300, 512});
    auto ref = [&] {
      auto xr = x.detach().clone().requires_grad_();
      auto w = layer->weight.detach().clone().requires_grad_();
      auto b = bias ? layer->bias.detach().clone().requires_grad_() : torch::Tensor();
      auto y = torch::nn::functional::linear(xr, w, b);
      y.backward(g);
      return Grads{y.detach(), xr.grad(), w.grad(), bias ? b.grad() : torch::Tensor()};
    }();
    for (auto backend : {DenseBackend::kBlas, DenseBackend::kOneDnn, DenseBackend::kAuto}) {
      BackendScope scope(backend);
      auto got = run(layer, x, g);
      ASSERT_EQ(got.y.sizes(), ref.y.sizes());
      EXPECT_LT(max_rel(got.y, ref.y), 1e-5) << static_cast<int>(backend) << " bias " << bias;
      EXPECT_LT(max_rel(got.dx, ref.dx), 1e-5) << static_cast<int>(backend);
      EXPECT_LT(max_rel(got.dw, ref.dw), 1e-5) << static_cast<int>(backend);
      if (bias) EXPECT_LT(max_rel(got.db, ref.db), 1e-5) << static_cast<int>(backend);
    }
  }
}

TEST(Dense, TakesNonContiguousAndEmptyInputsOnOneDnn) {
  torch::manual_seed(1);
  BackendScope scope(DenseBackend::kOneDnn);
  Dense layer(64, 32);
  auto x = torch::randn({64, 40}).t();  // [40, 64], transposed strides
  ASSERT_FALSE(x.is_contiguous());
  auto expected = torch::nn::functional::linear(x, layer->weight, layer->bias);
  EXPECT_LT(max_rel(layer->forward(x), expected), 1e-5);
  auto empty = layer->forward(torch::randn({0, 7, 64}));
  EXPECT_EQ(empty.sizes(), (std::vector<int64_t>{0, 7, 32}));
}

TEST(Dense, NamesAnUnknownBackend) {
  EXPECT_EQ(parse_dense_backend("onednn"), DenseBackend::kOneDnn);
  try {
    parse_dense_backend("mkl");
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("'mkl'"), std::string::npos) << e.what();
  }
}

// Without autograd the matmul-sized attentions take the per-head path (attention.cpp); it must
// give what the autograd path gives, for self- and cross-attention, batch > 1.
TEST(AttentionByHead, MatchesTheAutogradPathWithinTolerance) {
  torch::manual_seed(2);
  for (int64_t context : {0, 48}) {
    Attention attn(AttentionOptions(64, 4).context_width(context));
    auto x = torch::randn({3, 50, 64});                                     // 50 x 50 x 16 > the broadcast bound
    auto c = context ? torch::randn({3, 70, context}) : torch::Tensor();   // 50 x 70 x 16
    auto with_grad = attn->forward(x, c).detach();
    torch::Tensor without;
    {
      torch::NoGradGuard no_grad;
      without = attn->forward(x, c);
    }
    ASSERT_EQ(without.sizes(), with_grad.sizes());
    EXPECT_LT(max_rel(without, with_grad), 1e-5) << "context " << context;
    if (context) {
      torch::NoGradGuard no_grad;
      EXPECT_LT(max_rel(attn->forward(x, attn->keys_values(c)), with_grad), 1e-5);
    }
  }
}

}  // namespace
}  // namespace egowam::model
