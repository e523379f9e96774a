#include "egowam/model/dense.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "egowam/model/attention.h"
#include "egowam/model/vision_stem.h"
#include "fixture.h"

namespace egowam::model {
namespace {

// Selects a Dense backend for one test through the kernel seam, and restores the selection.
struct BackendScope : KernelScope {
  explicit BackendScope(DenseBackend b) : KernelScope(kernels().with(b)) {}
};

// `all` less kGemm where this build has no oneDNN sgemm (a LibTorch with oneDNN inside).
std::vector<DenseBackend> backends(std::initializer_list<DenseBackend> all) {
  std::vector<DenseBackend> out;
  for (auto b : all)
    if (b != DenseBackend::kGemm || dense_gemm_available()) out.push_back(b);
  return out;
}

using testing::max_rel;
using testing::ThreadsScope;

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
    for (auto backend : backends({DenseBackend::kBlas, DenseBackend::kOneDnn, DenseBackend::kGemm, DenseBackend::kAuto})) {
      BackendScope scope(backend);
      auto got = run(layer, x, g);
      ASSERT_EQ(got.y.sizes(), ref.y.sizes());
      EXPECT_LT(max_rel(got.y, ref.y), 1e-5) << static_cast<int>(backend) << " bias " << bias;
      EXPECT_LT(max_rel(got.dx, ref.dx), 1e-5) << static_cast<int>(backend);
      EXPECT_LT(max_rel(got.dw, ref.dw), 1e-5) << static_cast<int>(backend);
      if (bias) {
        EXPECT_LT(max_rel(got.db, ref.db), 1e-5) << static_cast<int>(backend);
      }
    }
  }
}

// oneDNN's sgemm on every branch of its threading: one thread below 2^17 multiply-adds, the
// columns shared out in 16-column blocks below 1024 rows (an odd count, 100 = 64 + 36), oneDNN's
// own threads from 1024 rows, and a lone call when there are too few columns to share; forward,
// and the gradients of input, weight and bias, on one and two threads, with and without bias.
TEST(Dense, GemmMatchesTorchsLinearOnEveryThreadingBranch) {
#ifdef EGOWAM_LINKS_DNNL
  ASSERT_TRUE(dense_gemm_available()) << "the build linked libdnnl, but dnnl_sgemm did not resolve";
#else
  if (!dense_gemm_available()) GTEST_SKIP() << "no libdnnl in this build (a LibTorch that carries oneDNN inside)";
#endif
  torch::manual_seed(4);
  struct Case { int64_t rows, in, out; };
  for (int threads : {1, 2}) {
    ThreadsScope scope(threads);
    for (auto c : std::vector<Case>{{4, 64, 20}, {100, 256, 100}, {100, 1024, 256}, {1100, 64, 48}, {300, 128, 20}}) {
      for (bool bias : {true, false}) {
        Dense layer(torch::nn::LinearOptions(c.in, c.out).bias(bias));
        auto x = torch::randn({c.rows, c.in}), g = torch::randn({c.rows, c.out});
        Grads ref, got;
        {
          BackendScope scope(DenseBackend::kBlas);
          ref = run(layer, x, g);
        }
        {
          BackendScope scope(DenseBackend::kGemm);
          got = run(layer, x, g);
          torch::NoGradGuard no_grad;  // the path without a graph
          EXPECT_LT(max_rel(layer->forward(x), ref.y), 1e-5);
        }
        const auto what = std::to_string(c.rows) + "x" + std::to_string(c.in) + "x" + std::to_string(c.out) +
                          " threads " + std::to_string(threads) + " bias " + std::to_string(bias);
        EXPECT_LT(max_rel(got.y, ref.y), 1e-5) << what;
        EXPECT_LT(max_rel(got.dx, ref.dx), 1e-5) << what;
        EXPECT_LT(max_rel(got.dw, ref.dw), 1e-5) << what;
        if (bias) {
          EXPECT_LT(max_rel(got.db, ref.db), 1e-5) << what;
        }
      }
    }
  }
}

TEST(Dense, TakesNonContiguousAndEmptyInputsOnOneDnn) {
  torch::manual_seed(1);
  for (auto backend : backends({DenseBackend::kOneDnn, DenseBackend::kGemm})) {
    BackendScope scope(backend);
    Dense layer(64, 32);
    auto x = torch::randn({64, 40}).t();  // [40, 64], transposed strides
    ASSERT_FALSE(x.is_contiguous());
    auto expected = torch::nn::functional::linear(x, layer->weight, layer->bias);
    EXPECT_LT(max_rel(layer->forward(x), expected), 1e-5) << static_cast<int>(backend);
    auto empty = layer->forward(torch::randn({0, 7, 64}));
    EXPECT_EQ(empty.sizes(), (std::vector<int64_t>{0, 7, 32}));
  }
}

TEST(Dense, NamesAnUnknownBackend) {
  EXPECT_EQ(parse_dense_backend("onednn"), DenseBackend::kOneDnn);
  EXPECT_EQ(parse_dense_backend("gemm"), DenseBackend::kGemm);
  try {
    parse_dense_backend("mkl");
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("'mkl'"), std::string::npos) << e.what();
  }
}

struct AttentionScope : KernelScope {
  explicit AttentionScope(AttentionKernel k) : KernelScope(kernels().with(k)) {}
};

// The per-head BLAS attention gives LibTorch's (matmul or broadcast) outputs and gradients, for
// self- and cross-attention, batch > 1, sizes on both sides of the broadcast bound, with and
// without autograd, and through precomputed keys and values.
// On one thread and with the heads spread over two.
TEST(AttentionHeads, MatchesTorchsOpsForwardAndBackward) {
  torch::manual_seed(2);
  struct Case { int64_t n, m, context; int threads; };
  const int saved_threads = at::get_num_threads();
  for (auto c : std::vector<Case>{{50, 50, 0, 1}, {50, 70, 48, 1}, {5, 5, 0, 1}, {4, 16, 64, 1}, {50, 70, 48, 2},
                                  {4, 16, 64, 2}}) {
    at::set_num_threads(c.threads);
    Attention attn(AttentionOptions(64, 4).context_width(c.context));
    auto x = torch::randn({3, c.n, 64});
    auto ctx = c.context ? torch::randn({3, c.m, c.context}) : torch::Tensor();
    auto g = torch::randn({3, c.n, 64});
    auto run = [&](AttentionKernel kernel) {
      AttentionScope scope(kernel);
      attn->zero_grad();
      auto xi = x.clone().requires_grad_();
      auto ci = ctx.defined() ? ctx.clone().requires_grad_() : ctx;
      auto y = attn->forward(xi, ci);
      y.backward(g);
      std::vector<torch::Tensor> out{y.detach(), xi.grad().clone()};
      if (ci.defined()) out.push_back(ci.grad().clone());
      for (const auto& p : attn->parameters()) out.push_back(p.grad().clone());
      torch::NoGradGuard no_grad;
      out.push_back(attn->forward(x, ctx));
      if (ctx.defined()) out.push_back(attn->forward(x, attn->keys_values(ctx)));
      return out;
    };
    auto ref = run(AttentionKernel::kTorch), got = run(AttentionKernel::kHeads);
    ASSERT_EQ(got.size(), ref.size());
    for (size_t i = 0; i < ref.size(); ++i) {
      ASSERT_EQ(got[i].sizes(), ref[i].sizes()) << i;
      EXPECT_LT(max_rel(got[i], ref[i]), 1e-5) << "n " << c.n << " m " << c.m << " threads " << c.threads << " tensor " << i;
    }
  }
  at::set_num_threads(saved_threads);
  EXPECT_THROW(parse_attention_kernel("flash"), std::exception);
}

// A packed convolution gives torch's convolution at inference (ResNet shapes, with and without
// bias, strides 1 and 2, 1x1 to 7x7), and steps aside for autograd, training mode and a changed weight.
TEST(Conv, PackedInferenceMatchesTorchsConvolution) {
  torch::manual_seed(3);
  struct Case { int64_t in, out, kernel, stride, hw, batch; bool bias; };
  for (auto c : std::vector<Case>{{3, 16, 7, 2, 33, 1, false}, {16, 16, 3, 1, 14, 2, false}, {16, 32, 3, 2, 14, 1, false},
                                  {16, 32, 1, 2, 14, 1, false}, {32, 64, 1, 1, 7, 3, true}}) {
    Conv conv(torch::nn::Conv2dOptions(c.in, c.out, c.kernel).stride(c.stride).padding(c.kernel / 2).bias(c.bias));
    conv->eval();
    auto x = torch::randn({c.batch, c.in, c.hw, c.hw});
    const auto reference = [&] {
      torch::NoGradGuard no_grad;
      return torch::nn::functional::conv2d(x, conv->weight, torch::nn::functional::Conv2dFuncOptions()
                                                                 .bias(conv->bias)
                                                                 .stride(c.stride)
                                                                 .padding(c.kernel / 2));
    };
    conv->pack();
    ASSERT_TRUE(conv->packed());
    {
      c10::InferenceMode inference;
      EXPECT_LT(max_rel(conv->forward(x), reference()), 1e-5) << c.in << "->" << c.out << " k" << c.kernel;
    }
    // Autograd and training mode take the plain path, so gradients flow.
    auto y = conv->forward(x);
    ASSERT_TRUE(y.requires_grad());
    y.sum().backward();
    EXPECT_TRUE(conv->weight.grad().defined());
    conv->train();
    {
      torch::NoGradGuard no_grad;
      EXPECT_LT(max_rel(conv->forward(x), reference()), 1e-5);
    }
    conv->eval();
    // A weight changed in place (its version moves) is used, not the stale packed copy.
    {
      torch::NoGradGuard no_grad;
      conv->weight.mul_(-2);
      EXPECT_LT(max_rel(conv->forward(x), reference()), 1e-5);
    }
    // Inference really takes the packed copy: a raw write behind the version counter is not seen
    // until unpack() (the documented limit).
    conv->pack();
    c10::InferenceMode inference;
    const auto packed = conv->forward(x);
    conv->weight.data_ptr<float>()[0] += 1000.0f;
    EXPECT_TRUE(torch::equal(conv->forward(x), packed));
    conv->unpack();
    EXPECT_FALSE(torch::equal(conv->forward(x), packed));
  }
  VisionStem stem(VisionStemOptions(8, 4, 32).groups(4));
  EXPECT_EQ(pack_convolutions(*stem), 1 + 4 * 4 + 3 + 1);  // stem conv, 4 stages x 2 blocks x 2, 3 downsamples, proj
  EXPECT_EQ(pack_convolutions(*stem, false), 21);
}

// The oneDNN max-pool gives torch's maxima and gradients, with the ties a ReLU leaves (zeros),
// odd and even sizes, and a non-contiguous input.
TEST(MaxPool3x3Stride2, MatchesTorchsMaxPoolForwardAndBackward) {
  torch::manual_seed(3);
  for (auto shape : std::vector<std::vector<int64_t>>{{4, 8, 32, 32}, {2, 5, 17, 23}}) {
    auto x0 = torch::relu(torch::randn(shape));
    auto g = torch::randn({shape[0], shape[1], (shape[2] - 1) / 2 + 1, (shape[3] - 1) / 2 + 1});
    auto a = x0.clone().requires_grad_(), b = x0.clone().requires_grad_();
    auto ya = torch::max_pool2d(a, 3, 2, 1);
    auto yb = max_pool_3x3_stride2(b);
    ASSERT_EQ(yb.sizes(), ya.sizes());
    EXPECT_TRUE(torch::equal(ya, yb));
    ya.backward(g);
    yb.backward(g);
    EXPECT_LT((a.grad() - b.grad()).abs().max().item<double>(), 1e-5);
  }
  auto t = torch::randn({2, 3, 9, 9}).transpose(2, 3);
  EXPECT_TRUE(torch::equal(max_pool_3x3_stride2(t), torch::max_pool2d(t, 3, 2, 1)));
}

}  // namespace
}  // namespace egowam::model
