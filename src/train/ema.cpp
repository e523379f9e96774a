#include "ema.h"

#include <map>

#include "egowam/io/safetensors.h"
#include "egowam/io/state_dict.h"
#include "egowam/model/checkpoint.h"

namespace egowam::train {

void Ema::init(const torch::nn::Module& module) {
  shadow.clear();
  for (const auto& p : module.named_parameters(true)) shadow.emplace_back(p.key(), p.value().detach().clone());
}

void Ema::update(const torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  size_t i = 0;
  for (const auto& p : module.named_parameters(true)) shadow[i++].second.mul_(decay).add_(p.value().detach(), 1 - decay);
}

void Ema::save(const std::string& path) const {
  std::map<std::string, torch::Tensor> tensors(shadow.begin(), shadow.end());
  io::save_safetensors(path, tensors, {{"format", model::kEmaFormat}});
}

void Ema::load(const std::string& path) {
  const auto saved = io::load_safetensors(path);
  for (auto& [name, t] : shadow) io::copy_state_tensor(saved, name, t, path, "EMA weights");
}

}  // namespace egowam::train
