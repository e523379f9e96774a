#include "validation.h"

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>
#include <mutex>

#include "egowam/core/config.h"
#include "egowam/core/device.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/runtime.h"
#include "egowam/data/action_chunk.h"
#include "egowam/data/normalizer.h"
#include "egowam/data/stats.h"
#include "egowam/model/checkpoint.h"
#include "egowam/model/model_config.h"
#include "egowam/train/validate.h"

namespace egowam::train {

ValidationSources validation_sources(const std::map<std::string, std::vector<io::EpisodeEntry>>& episodes,
                                     const std::map<std::string, data::ChunkSpec>& specs,
                                     const data::NormalizerStats& stats, LoaderOptions options,
                                     const std::string& what) {
  options.augment = false;
  ValidationSources out;
  for (const auto& [e, entries] : episodes) {
    check(specs.count(e), what, ".", e, ": an embodiment the model was not trained on");
    out[e] = std::make_unique<EmbodimentSource>(e, entries, specs.at(e), stats, options);
  }
  return out;
}

ChunkErrors chunk_errors(const EmbodimentSource& source, const std::vector<SampleRef>& refs, torch::Tensor sampled,
                         torch::Tensor mask) {
  ChunkErrors acc;
  sampled = sampled.to(torch::kCPU, torch::kFloat).contiguous();
  if (mask.defined()) mask = mask.to(torch::kCPU, torch::kFloat).contiguous();
  const auto& spec = source.spec();
  const int64_t k = spec.k, D = spec.dims(), per_arm = D / 2;
  check(sampled.dim() == 3 && sampled.size(0) == static_cast<int64_t>(refs.size()) && sampled.size(1) == k &&
            sampled.size(2) == D,
        "validation: sampled chunks of shape ", sampled.sizes(), " for ", refs.size(), " samples of [", k, ", ", D, "]");
  for (size_t b = 0; b < refs.size(); ++b) {
    std::vector<float> pred(sampled.data_ptr<float>() + b * k * D, sampled.data_ptr<float>() + (b + 1) * k * D);
    source.action_range().denormalize(pred.data(), k);
    std::vector<float> demo = source.raw_actions(refs[b]);
    bool counted[2];
    for (int arm = 0; arm < 2; ++arm) {
      counted[arm] = !mask.defined() || mask.data_ptr<float>()[b * D + arm * per_arm] != 0.0f;
      if (counted[arm]) continue;
      // An idle or untracked arm's values may not decode (a rot6d of zeros): the identity
      // for both (rot6d: the first two columns of I).
      for (int64_t s = 0; s < k; ++s) {
        for (float* v : {pred.data() + s * D + arm * per_arm, demo.data() + s * D + arm * per_arm}) {
          std::fill_n(v, per_arm, 0.0f);
          if (spec.rotation == data::RotationRep::kRot6d) v[3] = v[7] = 1.0f;
        }
      }
    }
    const int64_t grip_dim = per_arm - 1;
    const bool holding[2] = {demo[grip_dim] >= 0.5f, demo[per_arm + grip_dim] >= 0.5f};
    for (int64_t s = 0; s < k; ++s) {
      const auto p = data::decode_step(pred.data() + s * D, spec.rotation, "validation: sampled chunk");
      const auto d = data::decode_step(demo.data() + s * D, spec.rotation, "validation: demonstrated chunk");
      for (int arm = 0; arm < 2; ++arm) {
        if (!counted[arm]) continue;
        const geo::SE3& Tp = arm == 0 ? p.T_cam_ee_left : p.T_cam_ee_right;
        const geo::SE3& Td = arm == 0 ? d.T_cam_ee_left : d.T_cam_ee_right;
        const double pos = (Tp.t - Td.t).norm();
        acc.pos_m += pos;
        if (holding[arm]) {
          acc.holding_pos_m += pos;
          ++acc.holding_count;
        }
        acc.rot_rad += Eigen::AngleAxisd(Tp.R.transpose() * Td.R).angle();
        acc.grip += std::abs(arm == 0 ? p.gripper_left - d.gripper_left : p.gripper_right - d.gripper_right);
        ++acc.count;
      }
    }
  }
  return acc;
}

std::vector<std::string> validation_columns(const std::string& e, bool world_head) {
  std::vector<std::string> out{"val/action/" + e};
  if (world_head) out.push_back("val/world/" + e);
  for (const char* c : {"val/pos_mm/", "val/rot_deg/", "val/grip/", "val/pos_mm_holding/"}) out.push_back(c + e);
  return out;
}

std::map<std::string, double> validation_losses(model::WamImpl& wam, const ValidationSources& sources, uint64_t seed,
                                                int64_t samples, const torch::Device& device) {
  std::map<std::string, double> out;
  if (sources.empty()) return out;
  torch::NoGradGuard no_grad;
  auto gen = at::detail::getDefaultCPUGenerator();
  torch::Tensor rng;
  {
    std::lock_guard<std::mutex> lock(gen.mutex());
    rng = gen.get_state();
  }
  const bool training = wam.is_training();
  wam.eval();
  constexpr int64_t kChunk = 64;
  for (const auto& [e, source] : sources) {
    const int64_t n = std::min(samples, source->num_samples());
    std::vector<SampleRef> refs;
    for (int64_t k = 0; k < n; ++k) refs.push_back(source->locate(k * source->num_samples() / n));
    double action = 0, world = 0;
    ChunkErrors errors;
    auto noise_gen = at::make_generator<at::CPUGeneratorImpl>(derive_seed(seed, "val-sample/" + e));
    const int64_t k = source->spec().k, D = source->spec().dims();
    for (int64_t first = 0; first < n; first += kChunk) {
      std::vector<SampleRef> chunk(refs.begin() + first, refs.begin() + std::min(n, first + kChunk));
      auto batch = source->make_batch(chunk, derive_seed(seed, "val/" + e), first);
      model::to_device(batch, device);
      const auto terms = wam.loss({batch});
      const double m = static_cast<double>(chunk.size());
      action += terms.at("action/" + e).item<double>() * m;
      if (terms.count("world/" + e)) world += terms.at("world/" + e).item<double>() * m;
      const auto noise = torch::randn({static_cast<int64_t>(chunk.size()), k, D}, noise_gen, torch::kFloat).to(device);
      errors += chunk_errors(*source, chunk, wam.sample_actions(batch, noise, wam.config().action_head.steps),
                             batch.action_mask);
    }
    out["val/action/" + e] = action / static_cast<double>(n);
    if (wam.has_world_head()) out["val/world/" + e] = world / static_cast<double>(n);
    out["val/pos_mm/" + e] = errors.pos_mm();
    out["val/rot_deg/" + e] = errors.rot_deg();
    out["val/grip/" + e] = errors.grip_mean();
    out["val/pos_mm_holding/" + e] = errors.holding_pos_mm();
  }
  wam.train(training);
  std::lock_guard<std::mutex> lock(gen.mutex());
  gen.set_state(rng);
  return out;
}

std::map<std::string, double> validate_checkpoint(const ValidateOptions& o) {
  check(o.samples > 0, "validate: --samples ", o.samples, " must be positive");
  Config config = model::load_checkpoint_config(o.checkpoint);
  if (!o.data.empty()) {  // replaces the run's own held-out data
    YAML::Node data(YAML::NodeType::Map);
    for (const auto& [e, dirs] : o.data) {
      YAML::Node list(YAML::NodeType::Sequence);
      for (const auto& d : dirs) list.push_back(d);
      data[e] = list;
    }
    config.set_node("train.val.data", data);
  }
  const auto episodes = validation_episodes(config);
  check(!episodes.empty(), o.checkpoint, ": no held-out data (give --data EMBODIMENT=DIR, or a run with train.val.data)");
  const auto m = model::ModelConfig::from_config(config);
  std::vector<std::string> embodiments;
  for (const auto& e : m.embodiments) embodiments.push_back(e.name);
  const auto specs = data::chunk_specs_for(config, embodiments);
  const auto stats = data::NormalizerStats::load(fs::join(o.checkpoint, "stats.json"));
  LoaderOptions loader = LoaderOptions::from_config(config, embodiments);
  expect_current_caches(loader, config);
  const auto sources = validation_sources(episodes, specs, stats, loader, o.checkpoint + ": train.val.data");
  model::Wam wam(m, /*with_world_head=*/true);
  model::load_inference_weights(o.checkpoint, *wam, model::parse_inference_weights(o.weights, "validate --weights"));
  const torch::Device device = parse_device(o.device, "validate --device");
  wam->to(device);
  return validation_losses(*wam, sources, config.get<uint64_t>("seed", 0), o.samples, device);
}

}  // namespace egowam::train
