// The trainer's EMA of the weights (src/train/ema.h).
#include "train/ema.h"

#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>

#include <filesystem>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"

namespace egowam::train {
namespace {

// shadow = decay * shadow + (1 - decay) * weights, parameter by parameter, and back from disk.
TEST(Ema, AveragesTheWeightsAndReadsBackWhatItSaved) {
  torch::manual_seed(3);
  torch::nn::Linear layer(3, 2);
  Ema ema;
  ema.decay = 0.9;
  ema.init(*layer);
  ASSERT_EQ(ema.shadow.size(), 2u);  // weight, bias
  const torch::Tensor start = layer->weight.detach().clone();
  {
    torch::NoGradGuard no_grad;
    layer->weight.add_(1.0);
  }
  ema.update(*layer);
  EXPECT_TRUE(torch::allclose(ema.shadow[0].second, 0.9 * start + 0.1 * (start + 1.0), 1e-6, 1e-6));
  EXPECT_TRUE(torch::allclose(ema.shadow[1].second, layer->bias.detach()));  // unchanged weights stay
  EXPECT_NE(ema.shadow[0].second.data_ptr(), layer->weight.data_ptr()) << "a copy, not the weights";

  const std::string dir = (std::filesystem::temp_directory_path() / ("egowam_ema_test_" + std::to_string(getpid()))).string();
  fs::ensure_dir(dir);
  const std::string path = fs::join(dir, "ema.safetensors");
  ema.save(path);
  Ema back;
  back.init(*layer);
  back.load(path);
  EXPECT_TRUE(torch::equal(back.shadow[0].second, ema.shadow[0].second));
  torch::nn::Linear other(4, 2);  // another shape: an error naming the file
  Ema wrong;
  wrong.init(*other);
  EXPECT_THROW(wrong.load(path), Error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace egowam::train
