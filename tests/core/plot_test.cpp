#include "egowam/core/plot.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "egowam/core/error.h"

namespace egowam {
namespace {

class PlotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / "egowam_plot_test";
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const char* name) { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

// A decodable PNG of the requested size, with more than one colour drawn on it.
void expect_png(const std::string& path, int width, int height) {
  cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty()) << path;
  EXPECT_EQ(image.cols, width);
  EXPECT_EQ(image.rows, height);
  cv::Mat grey;
  cv::extractChannel(image, grey, 0);
  double lo, hi;
  cv::minMaxLoc(grey, &lo, &hi);
  EXPECT_LT(lo, hi);
}

TEST_F(PlotTest, LinesBarsAndScatterWriteValidPngs) {
  LinePlot lines{"loss", "step", "loss", true, 640, 400};
  // Underscores in the output path must survive (they are escaped only in labels).
  plot_lines(path("loss_curve.png"), lines, {{"action/robot", {0, 1, 2, 3}, {1.0, 0.5, 0.25, NAN}}, {"world_x", {0, 3}, {2, 1}}});
  expect_png(path("loss_curve.png"), 640, 400);

  BarPlot bars{"success", "rate", {"id", "ood"}, 0, 1, 700, 400};
  plot_bars(path("bars.png"), bars, {{"BC", {0.5, 0.3}, {0.4, 0.2}, {0.6, 0.4}}, {"WAM", {0.7, 0.5}, {0.6, 0.4}, {0.8, 0.6}}});
  expect_png(path("bars.png"), 700, 400);

  plot_scatter(path("scatter.png"), "embeddings", {{"robot", {0, 1}, {0, 1}}, {"human", {1, 0}, {0, 1}}}, 500, 500);
  expect_png(path("scatter.png"), 500, 500);
  // No temporary files are left beside the outputs.
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir_)) files += entry.is_regular_file();
  EXPECT_EQ(files, 3);
}

TEST_F(PlotTest, MismatchedSeriesIsAnErrorAndWritesNothing) {
  EXPECT_THROW(plot_lines(path("bad.png"), LinePlot{}, {{"s", {0, 1}, {0}}}), Error);
  EXPECT_THROW(plot_timeline(path("bad.png"), TimelinePlot{}, {{"s", {0, 1}, {1}, {1, 1}}}), Error);
  EXPECT_FALSE(std::filesystem::exists(path("bad.png")));
}

}  // namespace
}  // namespace egowam
