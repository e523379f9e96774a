#pragma once
// The co-training loop (paper Sec. 4.3): AdamW, warm-up + cosine schedule, gradient clipping,
// optional EMA weights, per-embodiment batches from the loader, loss terms logged separately.
//
// Run folder:
//   config.yaml          the resolved config of the run
//   stats.json           normaliser computed over the training episodes
//   metrics.csv          step, loss terms, grad_norm, lr, samples_per_s, loader_wait_s, and
//                        every train.diagnostics_every steps the transfer diagnostics:
//                        grad/<emb>/<group>  norm of that embodiment's share of the loss's
//                                            gradient (model.loss_weighting, before clipping)
//                                            over one module group (kGradGroups)
//                        grad_cos/<group>    cosine between the first two embodiments' (in
//                                            name order: human, robot) gradients over a
//                                            shared group; grad_cos/shared over all of them
//                        with a world head: grad_term/{action,world}/<group> norms of the
//                                            action term's and the lambda-weighted world
//                                            term's gradients over the stems, the trunk and
//                                            their union (encoder); grad_cos_term/<group> the
//                                            cosine between the two
//   events.out.tfevents.* TensorBoard scalars (same values)
//   checkpoints/step_<N>/ model checkpoint (model/checkpoint.h) + optimizer.pt,
//                        trainer_state.pt (step, RNG, world size), ema.safetensors (when EMA is on)
//   checkpoints/latest   name of the newest complete checkpoint
//   loss.png             loss curves, written at the end
// Torch-free header: the CLI includes it.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "egowam/core/config.h"
#include "egowam/run/run_dir.h"

namespace egowam::train {

/// Module groups of the transfer diagnostics, by parameter-name prefix: ego_stem (stem_ego.),
/// wrist_stems (stem_wrist_), proprio_stems (stem_proprio_), trunk, action_head, world_head.
/// The shared ones (both embodiments reach them): ego_stem, trunk, action_head, world_head.
inline const std::vector<std::string> kGradGroups = {"ego_stem", "wrist_stems", "proprio_stems",
                                                     "trunk",    "action_head", "world_head"};
inline const std::vector<std::string> kSharedGradGroups = {"ego_stem", "trunk", "action_head", "world_head"};

struct TrainerOptions {
  int64_t steps = 1000;
  double lr = 3e-4, min_lr_ratio = 0.1;
  int64_t warmup_steps = 100;
  double weight_decay = 0.05, beta1 = 0.9, beta2 = 0.95;
  double grad_clip = 1.0;     ///< max global gradient norm; 0 disables
  double ema_decay = 0.0;     ///< 0: no EMA weights
  int64_t log_every = 10;
  /// Transfer diagnostics every this many steps (0: never); they cost one extra backward pass
  /// per embodiment on those steps.
  int64_t diagnostics_every = 100;
  /// Slices of every step's batch trained side by side, one thread each
  /// (model::WamImpl::backward_sharded; train.shards). 0: auto, one per intra-op thread where
  /// the model's stems are small (sim-small), else 1. Diagnostic steps run whole.
  int64_t shards = 0;
  int64_t checkpoint_every = 0;  ///< 0: only at the end
  int64_t keep_checkpoints = 2;
  std::string device = "cpu";  ///< cpu | cuda
  /// fp32 | bf16 (autocast around the forward: fp32 weights, gradients and optimiser state) |
  /// auto (bf16 on CUDA, fp32 on the CPU). train.bf16: true, the older key, means auto.
  std::string precision = "fp32";
  /// On CUDA: fp32 matmuls and convolutions may run in TF32 (train.tf32; core/device.h allow_tf32).
  bool tf32 = true;
  /// Stop after this many steps of this invocation (0: run to `steps`); for tests of resume.
  int64_t stop_after = 0;
  /// Data-parallel runs (train/distributed.h; train.dist.*): seconds a collective or the
  /// rendezvous may wait for the other ranks before every rank fails naming the one missing;
  /// gradient bucket size in MiB; whether the buckets' all-reduces start inside the backward
  /// (on the CPU; on CUDA they start after it); every this many steps the ranks compare a
  /// checksum of their weights (0: never); which c10d backend carries the CUDA tensors: gloo,
  /// nccl, or auto (nccl on CUDA where the build has it, train/distributed.h nccl_available()).
  double dist_timeout_s = 60;
  double dist_bucket_mb = 25;
  bool dist_overlap = true;
  int64_t dist_check_every = 100;
  std::string dist_backend = "auto";
  /// Held-out validation (train.val.*): with train.val.data.<embodiment> set (dataset folders
  /// whose every episode is held out), the action (and world) loss on `val_samples` frames per
  /// embodiment spread evenly over them, with fixed flow-matching draws, no augmentation and
  /// dropout off, every `val_every` steps and at the last step, as val/action/<embodiment>
  /// (val/world/<embodiment>) in metrics.csv. It draws nothing from the training stream.
  int64_t val_every = 500;
  int64_t val_samples = 128;

  /// train.* keys.
  static TrainerOptions from_config(const Config& config);
};

struct TrainResult {
  std::string run_dir;
  std::string checkpoint;       ///< newest checkpoint folder
  int64_t first_step = 0;       ///< where this invocation started
  int64_t last_step = 0;        ///< one past the last step run
  std::vector<double> total_loss;  ///< per step run by this invocation
  std::map<std::string, double> last_terms;
};

/// Trains from `config` into `run_dir` (which must not hold a run yet). Under a launcher
/// (train/distributed.h: RANK/WORLD_SIZE or SLURM_*) every rank calls this with the same
/// config; train.batch is per rank, rank 0 alone writes the run folder, and TrainResult's
/// losses are the means over the ranks.
TrainResult train(const Config& config, const std::string& run_dir);
/// Resumes the run in `run_dir` from its latest checkpoint; `overrides` may change train.*
/// (e.g. train.steps) but not the model or data.
TrainResult resume(const std::string& run_dir, const std::vector<std::string>& overrides = {});

}  // namespace egowam::train
