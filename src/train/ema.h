#pragma once
// The exponential moving average of a module's parameters (train.ema_decay), saved beside the
// weights as ema.safetensors (model/checkpoint.h kEmaFile), which policies prefer.
#include <torch/torch.h>

#include <string>
#include <utility>
#include <vector>

namespace egowam::train {

struct Ema {
  double decay = 0;
  /// The averaged parameters, in the module's named_parameters() order.
  std::vector<std::pair<std::string, torch::Tensor>> shadow;

  /// Starts the average at the module's parameters.
  void init(const torch::nn::Module& module);
  /// shadow = decay * shadow + (1 - decay) * parameters.
  void update(const torch::nn::Module& module);
  void save(const std::string& path) const;
  /// Reads a saved average into `shadow` (init first); throws naming the file and tensor.
  void load(const std::string& path);
};

}  // namespace egowam::train
