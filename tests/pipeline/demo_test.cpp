#include "egowam/pipeline/demo.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <sstream>

#include "egowam/core/config.h"
#include "egowam/core/fs.h"
#include "egowam/io/dataset.h"
#include "egowam/data/normalizer.h"

namespace egowam::pipeline {
namespace {
namespace stdfs = std::filesystem;

class DemoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = stdfs::temp_directory_path() / ("egowam_demo_" + std::to_string(getpid()));
    stdfs::remove_all(dir_);
    stdfs::create_directories(dir_);
  }
  void TearDown() override { stdfs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  stdfs::path dir_;
};

TEST_F(DemoTest, DemoWritesDatasetStatsConfigAndSummary) {
  Config config = Config::from_string(
      "seed: 3\n"
      "demo: {out: " + path("demo") + ", episodes: {robot: 2, human: 2}}\n"
      "synthetic: {length: 40, height: 16, width: 16}\n"
      "data: {horizon_s: {human: 1.0, robot: 1.5}, chunk_k: 8, rotation: ypr}\n");
  std::ostringstream out;
  DemoResult result = run_demo(config, out);
  EXPECT_EQ(result.episodes, 4);
  EXPECT_EQ(result.frames, 160);
  EXPECT_TRUE(stdfs::exists(path("demo/config.yaml")));
  EXPECT_EQ(Config::load(path("demo/config.yaml")).get<int>("demo.episodes.robot"), 2);
  EXPECT_TRUE(stdfs::exists(path("demo/dataset/manifest.json")));
  EXPECT_TRUE(stdfs::exists(path("demo/inspect.txt")));
  EXPECT_EQ(fs::read_text(path("demo/inspect.txt")), out.str());
  data::NormalizerStats stats = data::NormalizerStats::load(path("demo/dataset/stats.json"));
  EXPECT_EQ(stats.at("robot", "action").dims(), 14);  // pooled over the chunk steps
  // A second run replaces the dataset in place.
  config.set("demo.episodes.human", 1);
  std::ostringstream again;
  EXPECT_EQ(run_demo(config, again).episodes, 3);
  EXPECT_EQ(io::Dataset::open(path("demo/dataset")).count_of("human"), 1);
}

TEST_F(DemoTest, NeedsBothEmbodiments) {
  Config config = Config::from_string("demo: {out: " + path("demo") + ", episodes: {robot: 2, human: 0}}\n");
  std::ostringstream out;
  EXPECT_THROW(run_demo(config, out), Error);
}

}  // namespace
}  // namespace egowam::pipeline
