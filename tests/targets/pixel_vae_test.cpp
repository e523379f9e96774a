#include "egowam/targets/pixel_vae.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "egowam/core/error.h"
#include "egowam/io/safetensors.h"
#include "egowam/io/state_dict.h"

namespace egowam::targets {
namespace {

TEST(PixelVae, DownsamplesByEightAndDecodesBackToTheInputSize) {
  torch::manual_seed(0);
  PixelVae vae(PixelVaeOptions().base_channels(8).latent_channels(4));
  auto x = torch::rand({2, 3, 32, 48}) * 2 - 1;
  auto [mean, logvar] = vae->encode(x);
  EXPECT_EQ(mean.sizes(), (std::vector<int64_t>{2, 4, 4, 6}));
  EXPECT_EQ(logvar.sizes(), mean.sizes());
  EXPECT_EQ(vae->decode(mean).sizes(), x.sizes());
  EXPECT_THROW(vae->encode(torch::rand({1, 3, 30, 32})), c10::Error);
  VaeLoss loss = vae_loss(vae, x, 1e-3);
  EXPECT_GT(loss.reconstruction.item<double>(), 0);
  EXPECT_GE(loss.kl.item<double>(), 0);
}

TEST(PixelVae, WeightsRoundTripThroughSafetensors) {
  torch::manual_seed(1);
  PixelVaeOptions opt = PixelVaeOptions().base_channels(8).latent_channels(4);
  PixelVae vae(opt);
  const auto path = (std::filesystem::temp_directory_path() / "egowam_vae_test.safetensors").string();
  io::save_safetensors(path, io::module_state(*vae), vae_metadata(opt));
  PixelVae back = load_pixel_vae(path);
  vae->eval();
  auto x = torch::rand({1, 3, 16, 16}) * 2 - 1;
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::equal(back->latent(x), vae->latent(x)));
  // A file without the VAE's metadata is refused with a message naming it.
  io::save_safetensors(path, io::module_state(*vae));
  try {
    load_pixel_vae(path);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("egowam-pixel-vae"), std::string::npos) << e.what();
  }
}

TEST(Taehv, KeyLayoutShapesAndWeightRoundTrip) {
  torch::manual_seed(2);
  TaehvOptions opt = TaehvOptions().latent_channels(4).width(8).decoder_widths({16, 8, 8, 8});
  Taehv model(opt);
  auto state = io::module_state(*model);
  // Keys by Sequential position, as in the published checkpoints.
  EXPECT_EQ(state.at("encoder.0.weight").sizes(), (std::vector<int64_t>{8, 3, 3, 3}));
  EXPECT_EQ(state.at("encoder.2.conv.weight").sizes(), (std::vector<int64_t>{8, 16, 1, 1}));  // TPool(2)
  EXPECT_EQ(state.at("encoder.3.weight").sizes(), (std::vector<int64_t>{8, 8, 3, 3}));        // stride-2, no bias
  EXPECT_FALSE(state.count("encoder.3.bias"));
  EXPECT_EQ(state.at("encoder.4.conv.0.weight").sizes(), (std::vector<int64_t>{8, 16, 3, 3}));  // MemBlock
  EXPECT_EQ(state.at("encoder.17.weight").sizes(), (std::vector<int64_t>{4, 8, 3, 3}));
  EXPECT_EQ(state.at("decoder.1.weight").sizes(), (std::vector<int64_t>{16, 4, 3, 3}));
  EXPECT_EQ(state.at("decoder.13.conv.weight").sizes(), (std::vector<int64_t>{16, 8, 1, 1}));  // TGrow(2)
  EXPECT_EQ(state.at("decoder.22.weight").sizes(), (std::vector<int64_t>{3, 8, 3, 3}));

  // 8x spatial, 4x temporal.
  torch::NoGradGuard no_grad;
  model->eval();
  auto video = torch::rand({1, 8, 3, 16, 24});
  auto z = model->encode_video(video);
  EXPECT_EQ(z.sizes(), (std::vector<int64_t>{1, 2, 4, 2, 3}));
  EXPECT_EQ(model->decode_video(z).sizes(), video.sizes());
  // Memory blocks make frame 1's latent depend on earlier frames.
  auto changed = video.clone();
  changed.select(1, 0).fill_(0.5);
  EXPECT_FALSE(torch::allclose(model->encode_video(changed).select(1, 1), z.select(1, 1)));

  const auto path = (std::filesystem::temp_directory_path() / "egowam_taehv_test.safetensors").string();
  io::save_safetensors(path, state);
  Taehv loaded = load_taehv(path);
  EXPECT_EQ(loaded->options.latent_channels(), 4);
  EXPECT_EQ(loaded->options.decoder_widths(), (std::vector<int64_t>{16, 8, 8, 8}));
  EXPECT_TRUE(torch::equal(loaded->encode_video(video), z));
  state.erase("decoder.8.weight");
  io::save_safetensors(path, state);
  EXPECT_THROW(load_taehv(path), Error);
}

}  // namespace
}  // namespace egowam::targets
