#pragma once
// Small picture helpers shared by the target pictures (viz.h) and the study's looks inside
// trained runs (analysis/analysis.h): tensors to OpenCV images, PCA-to-RGB features, atomic PNGs.
#include <opencv2/core.hpp>
#include <torch/torch.h>

#include <string>

namespace egowam {
struct CameraStream;
}

namespace egowam::targets {

/// Frame t of a camera as a BGR image, each pixel repeated `scale` x `scale`.
cv::Mat frame_bgr(const CameraStream& camera, int64_t t, int scale);

/// [3, H, W] RGB in [0, 1] -> BGR image, each pixel repeated `scale` x `scale`.
cv::Mat tensor_to_bgr(const torch::Tensor& chw01, int scale = 1);

/// Features [N, D] as RGB [3, grid_h, grid_w] in [0, 1]: their projection on the first three
/// principal components of `basis` [M, D] (centred on basis's mean), scaled by basis's range.
torch::Tensor pca_rgb(const torch::Tensor& features, const torch::Tensor& basis, int64_t grid_h, int64_t grid_w);

/// Writes `image` as a PNG at `path` atomically; throws egowam::Error naming the path.
void write_png(const std::string& path, const cv::Mat& image);

}  // namespace egowam::targets
