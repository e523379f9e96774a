#pragma once
// The co-training loader (paper Sec. 4.3): one mini-batch per embodiment per step, each with
// the embodiment's horizon and normaliser, the augmentations a policy needs and, when the
// world head wants one, its world target. A batch is a pure function of (seed, step): the
// sampled frames and the augmentation draws come from derive_seed(seed, "<emb>/<step>"), so a
// resumed run sees exactly the batches of an uninterrupted one. With N ranks
// (train/distributed.h) every rank draws the global batch of N x train.batch samples and makes
// its slice of it, so N ranks train on the samples of one process with N x the batch. Background
// workers prefetch (core/prefetch.h).
#include <torch/torch.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "egowam/core/config.h"
#include "egowam/data/action_chunk.h"
#include "egowam/io/dataset.h"
#include "egowam/data/normalizer.h"
#include "egowam/model/batch.h"
#include "egowam/core/prefetch.h"
#include "egowam/train/loader_options.h"

namespace egowam::targets {
struct TargetKind;
}

namespace egowam::train {

/// Embodiment -> its 'train' episodes, from train.data.<embodiment> (a dataset dir or a list);
/// throws naming the dataset when an embodiment has none.
std::map<std::string, std::vector<io::EpisodeEntry>> training_episodes(const Config& config);

/// Embodiment -> every episode of train.val.data.<embodiment> (held-out datasets; empty
/// without the key); throws naming the dataset when an embodiment has none.
std::map<std::string, std::vector<io::EpisodeEntry>> validation_episodes(const Config& config);
/// Fills options.cache_versions with what `egowam prepare` would write now under `config`
/// (a cached world-target kind only; it loads the encoder to hash its weights), so the
/// loader refuses caches made with other weights instead of training on them.
void expect_current_caches(LoaderOptions& options, const Config& config);

/// One sampled training example before batching (exposed for tests).
struct SampleRef {
  int64_t episode = 0;  // index into the embodiment's episode list
  int64_t t = 0;        // frame
};

/// The seed of sample `index` of a batch made with `seed` (EmbodimentSource::make_batch): its
/// augmentation shift and jitter, then its point-query seed, are the first draws of an
/// std::mt19937_64 seeded with it (exposed for tests).
uint64_t sample_seed(uint64_t seed, int64_t index);

/// Frames of one embodiment's episodes, with chunk spec and normaliser.
class EmbodimentSource {
 public:
  EmbodimentSource(std::string embodiment, std::vector<io::EpisodeEntry> entries, data::ChunkSpec spec,
                   const data::NormalizerStats& stats, const LoaderOptions& options);
  ~EmbodimentSource();

  const std::string& embodiment() const { return embodiment_; }
  const data::ChunkSpec& spec() const { return spec_; }
  int64_t num_samples() const { return total_; }
  int64_t num_episodes() const;
  const io::EpisodeEntry& entry(int64_t episode) const { return entries_[episode]; }
  /// The i-th valid (episode, frame) pair, i in [0, num_samples()).
  SampleRef locate(int64_t i) const;
  /// The frame at or after t + horizon whose world target pairs with frame t.
  int64_t future_frame(int64_t episode, int64_t t) const;
  /// A batch of `refs`: sample b's augmentation and flow-matching draws come from its own
  /// stream, (seed, first_index + b), so the shards of a batch (first_index = the shard's
  /// offset) draw what the whole batch would.
  model::EmbodimentBatch make_batch(const std::vector<SampleRef>& refs, uint64_t seed, int64_t first_index = 0) const;
  /// The demonstrated action chunk at `ref` in physical units, not normalised ([k, D]).
  std::vector<float> raw_actions(const SampleRef& ref) const;
  /// The action normaliser (stats of this embodiment), to map the model's output back.
  const data::QuantileRange& action_range() const { return action_range_; }

 private:
  struct Episode;
  void load_cache(Episode& episode, const io::EpisodeEntry& entry);
  std::string embodiment_;
  std::vector<io::EpisodeEntry> entries_;
  data::ChunkSpec spec_;
  data::QuantileRange action_range_, proprio_range_;
  LoaderOptions options_;
  /// The world target's kind (options_.world_target), resolved once; null: no world target.
  const targets::TargetKind* world_kind_ = nullptr;
  /// A point-query kind's sampler (options_.point_sampler, else the kind's defaults).
  targets::PointQuerySampler point_sampler_;
  bool track_parts_ = false;  // every episode's tracks record what each point lies on (tracks/part)
  std::vector<std::unique_ptr<Episode>> episodes_;
  std::vector<int64_t> offsets_;  // prefix sums of valid frames, [E + 1]
  int64_t total_ = 0;
};

/// All embodiments' sources and the step -> batches function, with prefetching.
class CoTrainLoader {
 public:
  /// `datasets`: embodiment -> its episodes (train split). Errors name the embodiment.
  CoTrainLoader(const std::map<std::string, std::vector<io::EpisodeEntry>>& datasets,
                const std::map<std::string, data::ChunkSpec>& specs, const data::NormalizerStats& stats,
                LoaderOptions options);
  ~CoTrainLoader();

  /// The batches of `step`, one per embodiment, in embodiment-name order.
  std::vector<model::EmbodimentBatch> make(int64_t step) const;
  /// Starts background workers at `first_step`; next() then yields make(first_step), ...
  void start(int64_t first_step);
  std::vector<model::EmbodimentBatch> next(double* waited_s = nullptr);

  const EmbodimentSource& source(const std::string& embodiment) const;
  std::vector<std::string> embodiments() const;
  const LoaderOptions& options() const { return options_; }

 private:
  LoaderOptions options_;
  std::map<std::string, std::unique_ptr<EmbodimentSource>> sources_;
  std::unique_ptr<OrderedPrefetcher<std::vector<model::EmbodimentBatch>>> prefetch_;
};

}  // namespace egowam::train
