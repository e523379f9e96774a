#include "validation.h"

#include <ATen/CPUGeneratorImpl.h>

#include <mutex>

#include "egowam/core/config.h"
#include "egowam/core/device.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/runtime.h"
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
    for (int64_t first = 0; first < n; first += kChunk) {
      std::vector<SampleRef> chunk(refs.begin() + first, refs.begin() + std::min(n, first + kChunk));
      auto batch = source->make_batch(chunk, derive_seed(seed, "val/" + e), first);
      model::to_device(batch, device);
      const auto terms = wam.loss({batch});
      const double m = static_cast<double>(chunk.size());
      action += terms.at("action/" + e).item<double>() * m;
      if (terms.count("world/" + e)) world += terms.at("world/" + e).item<double>() * m;
    }
    out["val/action/" + e] = action / static_cast<double>(n);
    if (wam.has_world_head()) out["val/world/" + e] = world / static_cast<double>(n);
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
