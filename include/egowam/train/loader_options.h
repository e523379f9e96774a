#pragma once
// The co-training loader's options (train/loader.h), torch-free so that plans and reports can
// read them without LibTorch.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "egowam/core/config.h"
#include "egowam/targets/target_kind.h"

namespace egowam::train {

struct LoaderOptions {
  /// Mini-batch size per embodiment (train.batch.<embodiment>). Default: 8 each.
  std::map<std::string, int64_t> batch_size;
  /// Background workers and how many steps they may run ahead (train.loader.*).
  int workers = 2, depth = 4;
  /// Random shift: pad by `shift_px` (edge replicate) and crop back (train.augment.shift_px).
  int shift_px = 4;
  /// Colour jitter: brightness and contrast factors in [1 - j, 1 + j] (train.augment.jitter).
  double jitter = 0.1;
  bool augment = true;
  /// Whether the shift applies to the ego image of a sample whose world target is cached
  /// (pixel latents, DINO features of the frame at t + T, computed unshifted): on, the head has
  /// to predict the future in a frame a few pixels off its input; the presets turn it off
  /// (train.augment.shift_cached_targets; a config without the key keeps the earlier
  /// behaviour, on). Flow3d's query pixels move with the shift either way.
  bool shift_cached_targets = true;
  uint64_t seed = 0;
  /// Data-parallel training: this process's rank among world_size; batch_size is per rank
  /// (set by the trainer from train/distributed.h, not from the config).
  int rank = 0, world_size = 1;
  /// The target kind the model's world head trains on (its registry entry's `target`,
  /// targets/target_kind.h); empty: no world target.
  std::string world_target;
  /// Batches in page-locked (pinned) host memory, made so by the workers, for copies to a GPU
  /// that do not block (set by the trainer when train.device is CUDA; CUDA LibTorch only).
  bool pin_memory = false;
  /// Query points per sample of a point-query kind (the head's entry's `queries`).
  int64_t world_queries = 0;
  /// A point-query kind's sampler, built from the config by the kind (targets/target_kind.h);
  /// empty: the kind's own with its defaults (a default Config).
  targets::PointQuerySampler point_sampler;
  /// Embodiment -> the version record a cached kind's files must carry (the target
  /// computer's, targets/target_kind.h: encoder weights hash, horizon, code version), set by
  /// expect_current_caches (train/loader.h). A cache with another record is stale: an error.
  std::map<std::string, std::string> cache_versions;

  static LoaderOptions from_config(const Config& config, const std::vector<std::string>& embodiments);
};

}  // namespace egowam::train
