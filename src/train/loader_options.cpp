#include "egowam/train/loader_options.h"

#include "egowam/core/error.h"
#include "egowam/model/model_config.h"
#include "egowam/model/world_heads/registry.h"
#include "egowam/targets/target_kind.h"

namespace egowam::train {

LoaderOptions LoaderOptions::from_config(const Config& config, const std::vector<std::string>& embodiments) {
  LoaderOptions o;
  for (const auto& e : embodiments) o.batch_size[e] = config.get<int64_t>("train.batch." + e, 8);
  o.workers = config.get<int>("train.loader.workers", o.workers);
  o.depth = config.get<int>("train.loader.depth", o.depth);
  o.augment = config.get<bool>("train.augment.enabled", o.augment);
  o.shift_px = config.get<int>("train.augment.shift_px", o.shift_px);
  o.jitter = config.get<double>("train.augment.jitter", o.jitter);
  o.shift_cached_targets = config.get<bool>("train.augment.shift_cached_targets", o.shift_cached_targets);
  o.seed = config.get<uint64_t>("seed", 0);
  const model::ModelConfig model = model::ModelConfig::from_config(config);
  const model::WorldHeadEntry& head = model::world_head(model.world.head);
  o.world_target = head.target;
  o.world_queries = head.queries(model.world);
  if (!o.world_target.empty()) {
    const targets::TargetKind& kind = targets::target_kind(o.world_target);
    if (kind.point_sampler) o.point_sampler = kind.point_sampler(config);
  }
  for (const auto& [e, b] : o.batch_size) {
    check(b > 0, config.source(), ": train.batch.", e, " = ", b, " must be positive");
  }
  check(o.shift_px >= 0, config.source(), ": train.augment.shift_px = ", o.shift_px, " must be >= 0");
  return o;
}

}  // namespace egowam::train
