#include "egowam/targets/frames.h"

#include <opencv2/imgproc.hpp>

#include "egowam/core/error.h"
#include "egowam/io/dataset.h"
#include "egowam/io/episode_store.h"

namespace egowam::targets {

torch::Tensor frame_to_tensor(const uint8_t* rgb, int height, int width, int size_h, int size_w) {
  cv::Mat src(height, width, CV_8UC3, const_cast<uint8_t*>(rgb));
  cv::Mat dst;
  if (height == size_h && width == size_w) dst = src.clone();
  else cv::resize(src, dst, cv::Size(size_w, size_h), 0, 0, cv::INTER_AREA);
  auto t = torch::from_blob(dst.data, {size_h, size_w, 3}, torch::kUInt8).clone();  // [H, W, 3]
  return t.permute({2, 0, 1}).to(torch::kFloat32) / 255.0;                         // [3, H, W]
}

torch::Tensor load_ego_frames(const std::vector<std::string>& dirs, int size, int64_t max_frames, int stride) {
  check(size > 0 && max_frames > 0 && stride > 0, "load_ego_frames: size ", size, ", max_frames ", max_frames,
        ", stride ", stride, " must be positive");
  io::Dataset dataset = io::Dataset::open(dirs);
  // Every stride-th frame of every episode is a candidate; when there are more than
  // max_frames, an evenly spaced subset of them over all datasets (not the first ones, which
  // would all come from the first dataset).
  int64_t candidates = 0;
  for (const auto& entry : dataset.episodes()) candidates += (entry.length + stride - 1) / stride;
  const double step = candidates > max_frames ? double(candidates) / double(max_frames) : 1.0;
  std::vector<torch::Tensor> frames;
  int64_t index = 0;       // candidate index
  double next = 0;         // next candidate to take
  for (const auto& entry : dataset.episodes()) {
    const int64_t count = (entry.length + stride - 1) / stride;
    if (next >= double(index + count)) {
      index += count;
      continue;
    }
    io::EpisodeReader reader(entry.path, /*read_tracks=*/false);
    if (!reader.has_camera("ego")) {
      index += count;
      continue;
    }
    const int h = reader.height("ego"), w = reader.width("ego");
    for (int64_t c = 0; c < count; ++c, ++index) {
      if (double(index) < next || static_cast<int64_t>(frames.size()) >= max_frames) continue;
      std::vector<uint8_t> rgb = reader.rgb("ego", c * stride);
      frames.push_back(frame_to_tensor(rgb.data(), h, w, size, size));
      next += step;
    }
  }
  if (frames.empty()) fail(dataset.description(), ": no ego frames to train on");
  return torch::stack(frames);  // [F, 3, size, size]
}

}  // namespace egowam::targets
