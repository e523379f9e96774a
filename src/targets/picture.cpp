#include "egowam/targets/picture.h"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/episode.h"

namespace egowam::targets {

cv::Mat frame_bgr(const CameraStream& camera, int64_t t, int scale) {
  cv::Mat rgb(camera.height, camera.width, CV_8UC3,
              const_cast<uint8_t*>(camera.rgb.data() + t * static_cast<size_t>(camera.height) * camera.width * 3));
  cv::Mat bgr, big;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  cv::resize(bgr, big, cv::Size(camera.width * scale, camera.height * scale), 0, 0, cv::INTER_NEAREST);
  return big;
}

cv::Mat tensor_to_bgr(const torch::Tensor& chw01, int scale) {
  auto hwc = (chw01.clamp(0, 1) * 255).to(torch::kUInt8).permute({1, 2, 0}).contiguous();
  cv::Mat rgb(static_cast<int>(hwc.size(0)), static_cast<int>(hwc.size(1)), CV_8UC3, hwc.data_ptr<uint8_t>());
  cv::Mat bgr, big;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  cv::resize(bgr, big, cv::Size(bgr.cols * scale, bgr.rows * scale), 0, 0, cv::INTER_NEAREST);
  return big;
}

torch::Tensor pca_rgb(const torch::Tensor& features, const torch::Tensor& basis, int64_t grid_h, int64_t grid_w) {
  check(features.size(0) == grid_h * grid_w, "pca_rgb: ", features.size(0), " features do not fill a ", grid_h, "x",
        grid_w, " grid");
  auto mean = basis.mean(0, true);
  auto v = std::get<2>(torch::linalg_svd(basis - mean, /*full_matrices=*/false)).slice(0, 0, 3).t();  // [D, 3]
  auto ref = torch::matmul(basis - mean, v);
  auto lo = std::get<0>(ref.min(0, true)), hi = std::get<0>(ref.max(0, true));
  auto pc = (torch::matmul(features - mean, v) - lo) / (hi - lo + 1e-8);  // [N, 3]
  return pc.t().reshape({3, grid_h, grid_w});
}

void write_png(const std::string& path, const cv::Mat& image) {
  fs::AtomicPath out(path);
  const std::string tmp = out.tmp() + ".png";
  if (!cv::imwrite(tmp, image)) fail(path, ": cannot write PNG");
  std::filesystem::rename(tmp, out.tmp());
  out.commit();
}

}  // namespace egowam::targets
