#include "egowam/model/flat_adamw.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <sstream>

namespace egowam::model {
namespace {

// Two layers and a parameter no loss reaches (as a world head in a BC run).
struct Net : torch::nn::Module {
  torch::nn::Linear a{nullptr}, b{nullptr};
  torch::Tensor unused;
  Net() {
    a = register_module("a", torch::nn::Linear(5, 7));
    b = register_module("b", torch::nn::Linear(7, 3));
    unused = register_parameter("unused", torch::randn({4}));
  }
  torch::Tensor forward(const torch::Tensor& x) { return b(torch::gelu(a(x))); }
};

void copy_weights(Net& from, Net& to) {
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < from.parameters().size(); ++i) to.parameters()[i].copy_(from.parameters()[i]);
}

torch::optim::AdamWOptions options() {
  return torch::optim::AdamWOptions(3e-2).betas({0.9, 0.95}).weight_decay(0.05).eps(1e-8);
}

// The loss of step `i` on a fixed batch: large enough gradients that clipping at 0.5 acts.
torch::Tensor loss_at(Net& net, int i) {
  torch::manual_seed(100 + i);
  auto x = torch::randn({16, 5}) * 3;
  auto y = torch::randn({16, 3}) * 3;
  return (net.forward(x) - y).pow(2).mean();
}

void expect_same_weights(Net& a, Net& b, double tolerance) {
  auto pa = a.parameters(), pb = b.parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i)
    EXPECT_TRUE(torch::allclose(pa[i], pb[i], tolerance, tolerance)) << "parameter " << i << ": max difference "
                                                                      << (pa[i] - pb[i]).abs().max().item<double>();
}

// Steps `net` with torch's AdamW and clip_grad_norm_; returns the norms before clipping.
std::vector<double> stock_steps(Net& net, torch::optim::AdamW& opt, int from, int to, double clip) {
  std::vector<double> norms;
  for (int i = from; i < to; ++i) {
    opt.zero_grad();
    loss_at(net, i).backward();
    norms.push_back(torch::nn::utils::clip_grad_norm_(net.parameters(), clip));
    opt.step();
  }
  return norms;
}

std::vector<double> flat_steps(Net& net, FlatAdamW& flat, int from, int to, double clip) {
  std::vector<double> norms;
  for (int i = from; i < to; ++i) {
    flat.zero_grad();
    loss_at(net, i).backward();
    flat.bind();
    norms.push_back(flat.clip_grad_norm(clip));
    flat.step();
  }
  return norms;
}

TEST(FlatAdamW, StepsAsTorchsAdamWWithClipping) {
  torch::manual_seed(1);
  Net stock_net, flat_net;
  copy_weights(stock_net, flat_net);
  const auto unused_before = stock_net.unused.clone();
  torch::optim::AdamW stock(stock_net.parameters(), options());
  torch::optim::AdamW held(flat_net.parameters(), options());
  FlatAdamW flat(held);
  auto stock_norms = stock_steps(stock_net, stock, 0, 8, 0.5);
  auto flat_norms = flat_steps(flat_net, flat, 0, 8, 0.5);
  ASSERT_TRUE(flat.bound());
  EXPECT_EQ(flat.flat_grad().numel(), 5 * 7 + 7 + 7 * 3 + 3);  // the unused parameter is not trained
  for (size_t i = 0; i < stock_norms.size(); ++i) {
    EXPECT_NEAR(flat_norms[i], stock_norms[i], 1e-5 * stock_norms[i]) << "step " << i;
    EXPECT_GT(stock_norms[i], 0.5) << "step " << i << " does not exercise clipping";
  }
  expect_same_weights(stock_net, flat_net, 1e-5);
  // Neither optimiser decays a parameter that never had a gradient.
  EXPECT_TRUE(torch::equal(flat_net.unused, unused_before));
  EXPECT_TRUE(torch::equal(stock_net.unused, unused_before));
  // The module's parameters are views into the flat buffer: what the optimiser wrote is what
  // the module computes with.
  EXPECT_EQ(flat_net.a->weight.data_ptr<float>() + flat_net.a->weight.numel(), flat_net.a->bias.data_ptr<float>());
}

// State saved from FlatAdamW's optimiser resumes in torch's AdamW and the other way round,
// with the same weights as uninterrupted torch AdamW.
TEST(FlatAdamW, ItsStateResumesEitherWay) {
  torch::manual_seed(2);
  Net reference, first, second, third;
  copy_weights(reference, first);
  torch::optim::AdamW reference_opt(reference.parameters(), options());
  stock_steps(reference, reference_opt, 0, 6, 0.5);

  // Flat for steps 0-2, saved; stock for 3-4, saved; flat again for step 5.
  torch::optim::AdamW first_opt(first.parameters(), options());
  FlatAdamW first_flat(first_opt);
  flat_steps(first, first_flat, 0, 3, 0.5);
  std::stringstream saved_flat;
  torch::save(first_opt, saved_flat);
  copy_weights(first, second);
  torch::optim::AdamW second_opt(second.parameters(), options());
  torch::load(second_opt, saved_flat);
  stock_steps(second, second_opt, 3, 5, 0.5);
  std::stringstream saved_stock;
  torch::save(second_opt, saved_stock);
  copy_weights(second, third);
  torch::optim::AdamW third_opt(third.parameters(), options());
  torch::load(third_opt, saved_stock);
  FlatAdamW third_flat(third_opt);
  flat_steps(third, third_flat, 5, 6, 0.5);
  expect_same_weights(reference, third, 1e-5);
}

TEST(FlatAdamW, AGradientForAParameterLeftOutAtBindIsAnError) {
  Net net;
  torch::optim::AdamW opt(net.parameters(), options());
  FlatAdamW flat(opt);
  flat.zero_grad();
  loss_at(net, 0).backward();
  flat.bind();
  flat.step();
  flat.zero_grad();
  (loss_at(net, 1) + net.unused.sum()).backward();
  try {
    flat.bind();
    FAIL() << "expected an error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("received a gradient after the first step"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace egowam::model
