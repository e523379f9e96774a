#include "egowam/targets/cache.h"
#include "egowam/targets/target_kind.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <random>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/dataset.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/safetensors.h"
#include "egowam/io/state_dict.h"
#include "egowam/targets/pixel_vae.h"
#include "egowam/targets/vit.h"
#include "io/full_disk.h"

namespace egowam::targets {
namespace {

namespace stdfs = std::filesystem;

struct CacheFixture : ::testing::Test {
  std::string dir, vae_path, vit_path;
  Config config;
  void SetUp() override {
    torch::manual_seed(0);
    dir = (stdfs::temp_directory_path() / "egowam_cache_test").string();
    stdfs::remove_all(dir);
    data::SyntheticOptions opt;
    opt.length = 24;
    opt.height = 32;
    opt.width = 32;
    opt.wrist_cameras = false;
    opt.num_tracks = 64;
    data::write_synthetic_dataset(dir + "/ds", 1, 1, 3, opt, true);
    PixelVaeOptions vopt = PixelVaeOptions().base_channels(8).latent_channels(4);
    PixelVae vae(vopt);
    vae_path = dir + "/vae.safetensors";
    io::save_safetensors(vae_path, io::module_state(*vae), vae_metadata(vopt));
    Vit vit(VitOptions().dim(16).depth(1).heads(2).mlp_dim(32).patch(8).pos_grid(4));
    vit_path = dir + "/vit.safetensors";
    io::save_safetensors(vit_path, vit_state(vit), {{"num_attention_heads", "2"}});
    config = Config::from_string(
        "data: {horizon_s: {human: 0.5, robot: 0.5}}\n"
        "targets:\n"
        "  flow3d: {num_queries: 16}\n"
        "  dino: {weights: " + vit_path + ", image_size: [32, 32]}\n"
        "  pixel: {weights: " + vae_path + ", image_size: [32, 32]}\n",
        "test");
  }
};

TEST(TargetTimesteps, FutureFrameIsNearestToTheHorizonAndOnlyValidFramesCount) {
  std::vector<int64_t> t_ns, t, fut;
  for (int i = 0; i < 10; ++i) t_ns.push_back(i * 100'000'000ll);  // 10 fps
  target_timesteps(t_ns, 0.3, &t, &fut);
  ASSERT_EQ(t.size(), 7u);  // frames 0..6 reach 0.3 s ahead within 0.9 s
  EXPECT_EQ(fut[0], 3);
  EXPECT_EQ(fut[6], 9);
}

TEST_F(CacheFixture, PrepareWritesResumesAndRebuildsStaleCaches) {
  PrepareReport first = prepare_targets(config, dir + "/ds", {"flow3d", "dino", "pixel"});
  EXPECT_EQ(first.computed, 6);
  EXPECT_EQ(first.skipped, 0);
  EXPECT_TRUE(fs::exists(dir + "/ds/targets/config.yaml"));
  io::Dataset dataset = io::Dataset::open(dir + "/ds");
  const auto& entry = dataset.episodes()[0];
  EpisodeTargets flow = read_target_cache(cache_path(dir + "/ds", "flow3d", entry.file));
  const int64_t V = static_cast<int64_t>(flow.t.size());
  ASSERT_GT(V, 0);
  EXPECT_EQ(flow.arrays.at("flow").shape, (std::vector<int64_t>{V, 16, 3}));
  EXPECT_EQ(flow.arrays.at("mask").shape, (std::vector<int64_t>{V, 16}));
  for (int64_t v = 0; v < V; ++v) EXPECT_GT(flow.t_future[v], flow.t[v]);
  EpisodeTargets dino = read_target_cache(cache_path(dir + "/ds", "dino", entry.file));
  EXPECT_EQ(dino.arrays.at("features").shape, (std::vector<int64_t>{V, 16, 16}));
  EXPECT_EQ(dino.attributes.at("grid"), "[4, 4]");
  EpisodeTargets pixel = read_target_cache(cache_path(dir + "/ds", "pixel", entry.file));
  EXPECT_EQ(pixel.arrays.at("latents").shape, (std::vector<int64_t>{V, 4, 4, 4}));

  // Second run: everything up to date.
  PrepareReport again = prepare_targets(config, dir + "/ds", {"flow3d", "dino", "pixel"});
  EXPECT_EQ(again.computed, 0);
  EXPECT_EQ(again.skipped, 6);

  // Interrupted run: a missing file is recomputed, the rest skipped.
  stdfs::remove(cache_path(dir + "/ds", "flow3d", entry.file));
  PrepareReport resumed = prepare_targets(config, dir + "/ds", {"flow3d"});
  EXPECT_EQ(resumed.computed, 1);
  EXPECT_EQ(resumed.skipped, 1);

  // Stale: another query count, another horizon, other weights.
  Config more_queries = config;
  more_queries.apply_override("targets.flow3d.num_queries=8");
  PrepareReport rebuilt = prepare_targets(more_queries, dir + "/ds", {"flow3d"});
  EXPECT_EQ(rebuilt.stale, 2);
  EXPECT_EQ(read_target_cache(cache_path(dir + "/ds", "flow3d", entry.file)).arrays.at("flow").shape[1], 8);
  Config longer = config;
  longer.apply_override("data.horizon_s.human=0.6");
  longer.apply_override("data.horizon_s.robot=0.6");
  EXPECT_EQ(prepare_targets(longer, dir + "/ds", {"dino"}).stale, 2);
  {
    PixelVaeOptions vopt = PixelVaeOptions().base_channels(8).latent_channels(4);
    PixelVae other(vopt);
    io::save_safetensors(vae_path, io::module_state(*other), vae_metadata(vopt));
  }
  EXPECT_EQ(prepare_targets(config, dir + "/ds", {"pixel"}).stale, 2);
}

TEST_F(CacheFixture, MissingWeightsAndUnknownKindsFailClearly) {
  Config no_weights = config;
  no_weights.apply_override("targets.dino.weights=''");
  try {
    prepare_targets(no_weights, dir + "/ds", {"dino"});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("targets.dino.weights is empty"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_target_kinds("flow3d,optical"), UsageError);
  EXPECT_EQ(parse_target_kinds("pixel,flow3d,pixel"), (std::vector<std::string>{"pixel", "flow3d"}));
}

// A full disk while writing a cache is one egowam error naming the cache file (no crash in
// HDF5's close), and no temporary is left.
TEST(TargetCache, FullDiskIsAnErrorNamingTheCacheAndLeavesNoTemporaries) {
  const auto result = testing::on_full_disk(256 * 1024, [](const std::string& dir) {
    EpisodeTargets targets;
    targets.kind = "dino";
    targets.t = {0, 1};
    targets.t_future = {1, 2};
    TargetArray features;
    features.shape = {2, 256, 384};
    std::mt19937 rng(3);
    std::normal_distribution<float> noise;  // incompressible: 768 kB on a 256 kB disk
    for (int64_t i = 0; i < 2 * 256 * 384; ++i) features.values.push_back(noise(rng));
    targets.arrays["features"] = std::move(features);
    write_target_cache(cache_path(fs::join(dir, "ds"), "dino", "episodes/ep_000000.h5"), targets, "v1");
  });
  if (!result.skip_reason.empty()) GTEST_SKIP() << "no tmpfs for a full disk: " << result.skip_reason;
  EXPECT_EQ(result.error.find("NOT AN EGOWAM ERROR"), std::string::npos) << result.error;
  EXPECT_NE(result.error.find("/ds/targets/dino/ep_000000.h5"), std::string::npos) << result.error;
  EXPECT_NE(result.error.find("No space left on device"), std::string::npos) << result.error;
  for (const std::string& left : result.leftovers) {
    EXPECT_EQ(left.find(".tmp"), std::string::npos) << left;
    EXPECT_NE(left, "ds/targets/dino/ep_000000.h5") << "a partial cache file";
  }
}

// prepare removes the cache temporaries a killed prepare left (their pid is gone).
TEST_F(CacheFixture, PrepareRemovesTheTemporariesOfKilledRuns) {
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);
  const std::string dead = std::to_string(child);
  const std::string cache_tmp = dir + "/ds/targets/flow3d/ep_000000.h5.tmp-" + dead + "-4";
  const std::string config_tmp = dir + "/ds/targets/config.yaml.tmp-" + dead + "-5";
  fs::ensure_dir(dir + "/ds/targets/flow3d");
  fs::write_text_atomic(cache_tmp, "partial");
  fs::write_text_atomic(config_tmp, "partial");
  EXPECT_EQ(prepare_targets(config, dir + "/ds", {"flow3d"}).computed, 2);
  EXPECT_FALSE(stdfs::exists(cache_tmp));
  EXPECT_FALSE(stdfs::exists(config_tmp));
}

}  // namespace
}  // namespace egowam::targets
