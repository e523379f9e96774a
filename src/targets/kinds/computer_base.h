#pragma once
// What the target kinds' computers share: the horizon per embodiment, the version record,
// the ego camera of an episode and batched encoding of its future frames. Private to
// src/targets/.
#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

#include "egowam/core/config.h"
#include "egowam/io/episode.h"
#include "egowam/targets/cache.h"
#include "egowam/targets/target_kind.h"

namespace egowam::targets {

/// data.horizon_s.<embodiment> of `config`.
double horizon_for(const Config& config, const std::string& embodiment);
/// The episode's ego camera with its images loaded; throws naming `source`.
const CameraStream& ego_camera(const Episode& episode, const std::string& source);
/// An [H, W] size at `key` (default `fallback`), both positive; throws naming the key.
std::vector<int64_t> config_size(const Config& config, const std::string& key, std::vector<int64_t> fallback);

// Base of the per-kind computers: horizon per embodiment and the version record.
class ComputerBase : public TargetComputer {
 public:
  explicit ComputerBase(const Config& config) : config_(config) {}
  std::string version(const std::string& embodiment) const override {
    nlohmann::json v = version_fields();
    v["kind"] = kind();
    v["code_version"] = kTargetsCodeVersion * 1000 + config_.get<int>("targets.cache_version", 1);
    v["horizon_s"] = horizon_for(config_, embodiment);
    return v.dump();
  }

 protected:
  virtual nlohmann::json version_fields() const = 0;
  // Frames t and their futures for an episode.
  void timesteps(const Episode& episode, EpisodeTargets& out) const {
    target_timesteps(episode.t_ns, horizon_for(config_, episode.meta.embodiment), &out.t, &out.t_future);
  }
  Config config_;
};

/// Encodes the future frames of an episode in batches with `encode` ([B,3,H,W] in [0,1] -> [B,...]).
torch::Tensor encode_future_frames(const Episode& episode, const std::vector<int64_t>& t_future,
                                   const std::vector<int64_t>& size, const std::string& source,
                                   const std::function<torch::Tensor(const torch::Tensor&)>& encode);
/// A float32 copy of a tensor with its shape.
TargetArray to_array(const torch::Tensor& t);

}  // namespace egowam::targets
