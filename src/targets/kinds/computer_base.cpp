#include "targets/kinds/computer_base.h"

#include "egowam/core/error.h"
#include "egowam/data/action_chunk.h"
#include "egowam/targets/frames.h"

namespace egowam::targets {

double horizon_for(const Config& config, const std::string& embodiment) {
  return data::ChunkSpec::from_config(config, embodiment).horizon_s;
}

const CameraStream& ego_camera(const Episode& episode, const std::string& source) {
  auto it = episode.cameras.find("ego");
  if (it == episode.cameras.end()) fail(source, ": episode has no camera/ego");
  if (it->second.rgb.empty()) fail(source, ": camera/ego/rgb was not loaded");
  return it->second;
}

std::vector<int64_t> config_size(const Config& config, const std::string& key, std::vector<int64_t> fallback) {
  auto v = config.get<std::vector<int64_t>>(key, fallback);
  check(v.size() == 2 && v[0] > 0 && v[1] > 0, config.source(), ": ", key, " must be [H, W] with positive sizes");
  return v;
}

torch::Tensor encode_future_frames(const Episode& episode, const std::vector<int64_t>& t_future,
                                   const std::vector<int64_t>& size, const std::string& source,
                                   const std::function<torch::Tensor(const torch::Tensor&)>& encode) {
  const CameraStream& cam = ego_camera(episode, source);
  const size_t frame_bytes = static_cast<size_t>(cam.height) * cam.width * 3;
  std::vector<torch::Tensor> outputs;
  torch::NoGradGuard no_grad;
  const size_t kBatch = 16;
  for (size_t begin = 0; begin < t_future.size(); begin += kBatch) {
    std::vector<torch::Tensor> batch;
    for (size_t i = begin; i < std::min(t_future.size(), begin + kBatch); ++i)
      batch.push_back(frame_to_tensor(cam.rgb.data() + t_future[i] * frame_bytes, cam.height, cam.width,
                                      static_cast<int>(size[0]), static_cast<int>(size[1])));
    outputs.push_back(encode(torch::stack(batch)).contiguous());
  }
  return torch::cat(outputs);
}

TargetArray to_array(const torch::Tensor& t) {
  auto c = t.to(torch::kFloat32).contiguous();
  TargetArray a;
  a.shape = c.sizes().vec();
  a.values.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  return a;
}

}  // namespace egowam::targets
