#include "egowam/io/inspect.h"

#include <Eigen/Dense>
#include <H5Cpp.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/dataset.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/episode_store.h"

namespace egowam::io {
namespace {
namespace stdfs = std::filesystem;

class InspectTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = stdfs::temp_directory_path() / ("egowam_inspect_" + std::to_string(getpid()) + "_" +
                                           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    stdfs::remove_all(dir_);
    stdfs::create_directories(dir_);
  }
  void TearDown() override { stdfs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  static data::SyntheticOptions tiny() {
    data::SyntheticOptions options;
    options.length = 40;
    options.height = 24;
    options.width = 32;
    return options;
  }
  stdfs::path dir_;
};

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// The summaries read no image, so a copy whose image chunks were overwritten passes them;
// --verify reads every frame and names the episode, for a dataset and for one file.
TEST_F(InspectTest, VerifyReadsEveryFrameAndNamesTheUnreadableEpisodes) {
  const auto entries = data::write_synthetic_dataset(path("ds"), 2, 1, 11, tiny());
  EXPECT_EQ(verify(path("ds")), "verified: 3 episode(s), 120 frames, every image read\n");
  const std::string victim = entries.at(1).path;
  haddr_t chunk = 0;  // where frame 20's ego image chunk lies in the file
  hsize_t chunk_bytes = 0;
  {
    H5::H5File file(victim, H5F_ACC_RDONLY);
    H5::DataSet rgb = file.openDataSet("camera/ego/rgb");
    unsigned filter_mask = 0;
    ASSERT_GE(H5Dget_chunk_info(rgb.getId(), rgb.getSpace().getId(), 20, nullptr, &filter_mask, &chunk, &chunk_bytes), 0);
  }
  ASSERT_GT(chunk_bytes, 8u);
  {
    std::fstream file(victim, std::ios::in | std::ios::out | std::ios::binary);
    file.seekp(static_cast<std::streamoff>(chunk));
    const std::string junk(chunk_bytes, '\xAB');
    file.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  EXPECT_NO_THROW(inspect(path("ds")));
  const std::string name = stdfs::path(victim).filename().string();
  for (const std::string& target : {path("ds"), victim}) {
    try {
      verify(target);
      ADD_FAILURE() << target << ": no error";
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_TRUE(contains(message, target + ": 1 of ")) << message;
      EXPECT_TRUE(contains(message, "episode(s) cannot be read: " + name)) << message;
    }
  }
}

TEST_F(InspectTest, EpisodeSummaryNamesWhatTheFileHolds) {
  data::SyntheticOptions options = tiny();
  options.depth = true;
  options.num_tracks = 5;
  Episode ep = data::make_synthetic_episode("robot", 3, options);
  write_episode(path("ep.h5"), ep);
  std::string text = inspect(path("ep.h5"));
  EXPECT_TRUE(contains(text, "embodiment  robot")) << text;
  EXPECT_TRUE(contains(text, "40 frames at 15.00 fps")) << text;
  EXPECT_TRUE(contains(text, "ego          32x24x3  static       yes    no")) << text;
  EXPECT_TRUE(contains(text, "wrist_left   32x24x3  moving")) << text;
  EXPECT_TRUE(contains(text, "left   ego camera")) << text;
  EXPECT_TRUE(contains(text, "joints            14 values")) << text;
  EXPECT_TRUE(contains(text, "tracks            5 points")) << text;
  EXPECT_TRUE(contains(text, "tracked           every frame (no pose/tracked)")) << text;
  EXPECT_TRUE(contains(text, "camera/ego/segmentation")) << text;
  EXPECT_FALSE(contains(text, "camera/ego/depth")) << text;
  // A frame exported as PNG decodes to the stored pixels (RGB order kept).
  export_frame_png(path("ep.h5"), "wrist_right", 7, path("frame.png"));
  cv::Mat bgr = cv::imread(path("frame.png"), cv::IMREAD_COLOR);
  ASSERT_EQ(bgr.rows, 24);
  ASSERT_EQ(bgr.cols, 32);
  const auto& rgb = ep.cameras.at("wrist_right").rgb;
  const size_t at = (7 * 24 * 32 + 5 * 32 + 9) * 3;  // frame 7, row 5, column 9
  EXPECT_EQ(bgr.at<cv::Vec3b>(5, 9)[0], rgb[at + 2]);
  EXPECT_EQ(bgr.at<cv::Vec3b>(5, 9)[2], rgb[at + 0]);
  // The ego-frame range matches T_world_cam^-1 * T_world_ee for the first frame's z.
  Eigen::Vector4d p_cam = ep.cameras.at("ego").T_world_cam[0].inverse() * ep.T_world_ee_left[0].col(3);
  EXPECT_GT(p_cam.z(), 0.0);
}

// pose/tracked, where an episode has it, is the share of frames each hand is tracked.
TEST_F(InspectTest, EpisodeSummaryGivesTheTrackedShareOfEachArm) {
  Episode ep = data::make_synthetic_episode("human", 4, tiny());
  ep.tracked.assign(static_cast<size_t>(ep.length() * 2), 1);
  for (int64_t t = 0; t < 10; ++t) ep.tracked[static_cast<size_t>(t * 2 + 1)] = 0;  // right hand lost for 10 of 40
  write_episode(path("ep.h5"), ep);
  const std::string text = inspect(path("ep.h5"));
  EXPECT_TRUE(contains(text, "tracked           left 100.0 %  right 75.0 % of frames")) << text;
  EXPECT_FALSE(contains(text, "pose/tracked")) << text;  // not among the missing keys
}

TEST_F(InspectTest, DatasetSummaryCountsPerEmbodimentTaskSplit) {
  data::write_synthetic_dataset(path("ds"), 5, 3, 11, tiny());
  std::string text = inspect(path("ds"));
  EXPECT_TRUE(contains(text, "episodes  8")) << text;
  EXPECT_TRUE(contains(text, "frames    320")) << text;
  EXPECT_TRUE(contains(text, "human       3         120")) << text;
  EXPECT_TRUE(contains(text, "robot       5         200")) << text;
  EXPECT_TRUE(contains(text, "synthetic_reach  3      5")) << text;
  EXPECT_TRUE(contains(text, "train  2      4")) << text;  // round(3 * 0.2) = 1 human val, round(5 * 0.2) = 1 robot
  EXPECT_TRUE(contains(text, "val    1      1")) << text;
  EXPECT_TRUE(contains(text, "ego 32x24, wrist_left 32x24, wrist_right 32x24")) << text;
  EXPECT_TRUE(contains(text, "human end-effector positions (m) in the ego camera frame at t, over 3 episodes")) << text;
}

TEST_F(InspectTest, MissingPathIsAnError) {
  EXPECT_THROW(inspect(path("nothing")), Error);
  EXPECT_THROW(inspect(dir_.string()), Error);  // a folder without manifest.json
}

}  // namespace
}  // namespace egowam::io
