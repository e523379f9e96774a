#include "egowam/io/import/fisheye.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "egowam/core/error.h"

namespace egowam::io::import {
namespace {

// Parameters of the order of Aria's RGB camera at 1408 px, scaled to 352 px.
FisheyeRadTanThinPrism camera() {
  return FisheyeRadTanThinPrism::from_params({152.0, 175.3, 176.1, 0.39, -0.36, -0.12, 1.1, -1.4, 0.56, 6e-4, -3e-4,
                                              -4e-4, 1e-4, 3e-4, -1e-4},
                                             "test");
}

TEST(Fisheye, ProjectUnprojectRoundTrip) {
  const auto cam = camera();
  for (double ax = -0.9; ax <= 0.9; ax += 0.15)
    for (double ay = -0.9; ay <= 0.9; ay += 0.15) {
      const Eigen::Vector3d ray(ax, ay, 1.0);
      const auto px = cam.project(ray * 2.5);
      ASSERT_TRUE(px);
      const auto back = cam.unproject(*px);
      ASSERT_TRUE(back) << ax << " " << ay;
      EXPECT_NEAR((*back - ray).norm(), 0.0, 1e-8) << ax << " " << ay;
    }
}

TEST(Fisheye, MatchesTheModelTermByTerm) {
  // One point computed by hand from the model's definition.
  FisheyeRadTanThinPrism c = FisheyeRadTanThinPrism::from_params(
      {100, 50, 40, 0.1, 0.01, 0, 0, 0, 0, 0.002, -0.001, 0.003, 0.0, -0.002, 0.0}, "test");
  const double a = 0.3, b = -0.2, r = std::hypot(a, b), th = std::atan(r);
  const double th_d = th * (1 + 0.1 * th * th + 0.01 * std::pow(th, 4));
  double ux = a / r * th_d, uy = b / r * th_d;
  const double r2 = ux * ux + uy * uy, dot = 2 * (ux * 0.002 + uy * -0.001);
  const double tx = ux * (1 + dot) + r2 * 0.002 + 0.003 * r2;
  const double ty = uy * (1 + dot) + r2 * -0.001 - 0.002 * r2;
  const auto px = c.project(Eigen::Vector3d(a, b, 1));
  ASSERT_TRUE(px);
  EXPECT_NEAR(px->x(), 100 * tx + 50, 1e-9);
  EXPECT_NEAR(px->y(), 100 * ty + 40, 1e-9);
  EXPECT_FALSE(c.project(Eigen::Vector3d(0, 0, -1)));
}

TEST(Fisheye, RejectsWrongParameterCount) {
  try {
    FisheyeRadTanThinPrism::from_params({1, 2, 3}, "calib.jsonl: line 4");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("calib.jsonl: line 4: FisheyeRadTanThinPrism needs 15 parameters"),
              std::string::npos);
  }
}

TEST(Fisheye, UndistortedDotLandsAtItsPinholeProjection) {
  // A bright dot drawn where the fisheye sees a 3D point must appear, after remapping, at
  // that point's pinhole projection.
  const auto cam = camera();
  const int W = 352, H = 352, w = 128, h = 96;
  const Eigen::Matrix3d K = centred_pinhole(60.0, w, h);
  cv::Mat map_x, map_y;
  build_undistort_maps(cam, K, w, h, map_x, map_y);
  for (const Eigen::Vector3d& p_cam : {Eigen::Vector3d(0.4, -0.3, 1.0), Eigen::Vector3d(-0.7, 0.5, 1.2)}) {
    cv::Mat src(H, W, CV_8UC1, cv::Scalar(0));
    const auto px = cam.project(p_cam);
    ASSERT_TRUE(px);
    cv::circle(src, cv::Point2d(px->x(), px->y()), 3, cv::Scalar(255), -1, cv::LINE_AA);
    cv::Mat out;
    cv::remap(src, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
    const cv::Moments m = cv::moments(out, false);
    ASSERT_GT(m.m00, 0);
    const Eigen::Vector3d uv = K * (p_cam / p_cam.z());
    EXPECT_NEAR(m.m10 / m.m00, uv.x(), 0.3);
    EXPECT_NEAR(m.m01 / m.m00, uv.y(), 0.3);
  }
}

}  // namespace
}  // namespace egowam::io::import
