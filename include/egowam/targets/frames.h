#pragma once
// Ego-camera frames of a dataset as training tensors for encoder pretraining.
#include <torch/torch.h>

#include <string>
#include <vector>

namespace egowam::targets {

/// Up to `max_frames` ego frames (every `stride`-th frame of every episode; when there are more,
/// an evenly spaced subset over all episodes of all datasets, so each dataset is represented)
/// of the datasets in `dirs`, resized (area) to size x size: [F, 3, size, size] float in [0, 1].
/// Throws naming the datasets when they hold no ego frames.
torch::Tensor load_ego_frames(const std::vector<std::string>& dirs, int size, int64_t max_frames, int stride = 1);

/// uint8 RGB [H, W, 3] -> float [3, size_h, size_w] in [0, 1] (area resize when sizes differ).
torch::Tensor frame_to_tensor(const uint8_t* rgb, int height, int width, int size_h, int size_w);

}  // namespace egowam::targets
