#pragma once
// The World Action Model (paper Sec. 4): stems -> shared trunk -> flow-matching action head
// and a swappable world head (training only).
//   loss = action + lambda * world, each term summed over the embodiments e in the step with
//   the weighting of model_config.h LossWeighting (default: every sample counts equally).
#include <torch/torch.h>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "egowam/model/action_head.h"
#include "egowam/model/batch.h"
#include "egowam/model/model_config.h"
#include "egowam/model/proprio_stem.h"
#include "egowam/model/trunk.h"
#include "egowam/model/vision_stem.h"
#include "egowam/model/world_heads/world_head.h"

namespace egowam::model {

class WamImpl : public torch::nn::Module {
 public:
  /// Builds stems for every configured embodiment, the trunk, the action head and, when
  /// `with_world_head`, the configured world head (initialised from `model.world.init_from`
  /// when set). The action-only policy passes false: no world-head parameters exist.
  explicit WamImpl(ModelConfig config, bool with_world_head = true);

  /// Stems + trunk for one batch (ego, wrist when the embodiment has them, proprio).
  /// The ego and wrist stems' tokens of a batch ([B, T, D] each, ego first), run as
  /// per_task says; encode adds the proprio tokens and runs the trunk.
  std::vector<std::pair<TokenGroup, torch::Tensor>> vision_tokens(const EmbodimentBatch& batch);
  TrunkOutput encode(const EmbodimentBatch& batch);
  /// Whether inference on images like `images` runs per task (model/parallel.h
  /// InferenceThreads): the stems side by side, the trunk and the action head on one thread.
  /// Only without autograd, on CPU, with two or more intra-op threads.
  bool per_task(const torch::Tensor& images) const;
  /// Loss terms for one co-training step: "action/<emb>", "world/<emb>" (each the mean over
  /// that embodiment's samples, for logs; world: over valid ones, 0 with no gradient weight
  /// when none is valid), "total/<emb>" (that embodiment's share of the total under the
  /// weighting; they sum to "total", so its gradient is the embodiment's gradient), "action",
  /// "world", "total".
  LossTerms loss(const std::vector<EmbodimentBatch>& batches);
  /// The co-training step's forward and backward over `shards` equal slices of every batch,
  /// side by side, each on one thread (model/parallel.h run_side_by_side): where a
  /// model's ops are too small to split over threads (sim-small: 0.068 s a step on one thread,
  /// 0.066 on two), the slices keep the threads busy instead. The shards are in-process ranks:
  /// each takes its slice's loss with the batch-wide normalisers (set_rank_mean's, and the
  /// shards' mean), the gradients are their average, added into the parameters' .grad in shard
  /// order (the same bits every run), and the returned terms, detached, are the shards' means.
  /// One shard is loss() and a backward of its "total". Throws shard_refusal's reason.
  LossTerms backward_sharded(const std::vector<EmbodimentBatch>& batches, int shards);
  /// Why `batches` cannot be split into `shards` ("" when they can): the shards must divide
  /// every batch, autograd be on, the batches be on the CPU without autocast (thread-local) and
  /// carry their own flow-matching (and world) draws and, where the trunk drops out in training
  /// (dropout, drop-path), their per-sample seeds, or the shards' draws would race for the
  /// global generator.
  std::string shard_refusal(const std::vector<EmbodimentBatch>& batches, int shards) const;
  /// The shards backward_sharded takes by default on `threads` intra-op threads: one per thread
  /// where the stems are small (under 2^26 FLOPs a stem image, measured; the step must also
  /// pass shard_refusal), else 1.
  int auto_shards(const std::vector<EmbodimentBatch>& batches, int threads) const;
  /// Data-parallel training: `mean` maps this rank's value of a batch-wide normaliser (the
  /// total valid world weight) to its mean over the ranks, so that the ranks' averaged
  /// gradients are those of one process with the whole batch. Unset: this batch's own.
  void set_rank_mean(std::function<double(double)> mean) { rank_mean_ = std::move(mean); }
  /// Normalised action chunk [B, k, d_a] by Euler integration from `noise` [B, k, d_a].
  torch::Tensor sample_actions(const EmbodimentBatch& batch, const torch::Tensor& noise, int64_t steps);
  /// A world-head sample for visualisation (shape of the target), from `noise`.
  torch::Tensor sample_world(const EmbodimentBatch& batch, const torch::Tensor& noise, int64_t steps);

  const ModelConfig& config() const { return config_; }
  bool has_world_head() const { return world_head_ != nullptr; }
  const std::shared_ptr<WorldHeadImpl>& world_head() const { return world_head_; }
  ActionHead& action_head() { return action_head_; }
  Trunk& trunk() { return trunk_; }
  VisionStem& ego_stem() { return ego_stem_; }
  /// The wrist / proprio stems of an embodiment (throws if it has none).
  VisionStem& wrist_stem(const std::string& embodiment);
  ProprioStem& proprio_stem(const std::string& embodiment);

 private:
  // loss() with `mean` for the batch-wide normalisers (rank_mean_ or the shards' mean).
  LossTerms loss(const std::vector<EmbodimentBatch>& batches, const std::function<double(double)>& mean);
  // Whether a stem image of this size costs under 2^log2_flops FLOPs (per_task's and
  // auto_shards' bounds: small enough that one thread per task or shard wins).
  bool small_stems(int64_t height, int64_t width, int log2_flops) const;

  ModelConfig config_;
  std::function<double(double)> rank_mean_;
  VisionStem ego_stem_ = nullptr;
  std::map<std::string, VisionStem> wrist_stems_;
  std::map<std::string, ProprioStem> proprio_stems_;
  Trunk trunk_ = nullptr;
  ActionHead action_head_ = nullptr;
  std::shared_ptr<WorldHeadImpl> world_head_;
};
TORCH_MODULE(Wam);

/// Number of parameter elements of a module whose dotted names start with `prefix`
/// ("" = all; e.g. "world_head.", "stem_", "trunk.", "action_head.").
int64_t parameter_count(const torch::nn::Module& module, const std::string& prefix = "");

}  // namespace egowam::model
