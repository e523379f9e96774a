#pragma once
// What the WAM trains on: one batch per embodiment, normalised, plus optional world targets.
#include <torch/torch.h>

#include <map>
#include <string>

namespace egowam::model {

/// A world-model target s_{t+T} for a batch, with the conditioning some heads need.
struct WorldTarget {
  /// pixel: VAE latent [B, C, h, w]; dino: patch features [B, N, D_feat]; flow3d: [B, M, 3]
  /// flow in metres, camera frame at t. Undefined: no world target in this batch.
  torch::Tensor target;
  /// [B] bool/float: 1 where the sample has a target. Undefined: all valid.
  torch::Tensor valid;
  /// flow3d: query pixel coordinates (u right, v down, pixels of the ego image) [B, M, 2].
  torch::Tensor query_uv;
  /// flow3d: query 3D positions at t, camera frame, metres [B, M, 3]; undefined when unknown.
  torch::Tensor query_xyz;
  /// flow3d: [B, M] bool/float, 1 where the point's flow is known. Undefined: all known.
  torch::Tensor point_mask;
  /// flow3d: [B, M] uint8, what each query lies on (TrackPart: 0 static, 1 object, 2 agent; 255
  /// unknown or padding), for the analysis's explained variance by part. Undefined: the tracks
  /// record no parts. The model never reads it.
  torch::Tensor query_part;
  /// [B] int64: each sample's seed for the head's flow-matching draws (the loader's, per
  /// sample, like EmbodimentBatch::flow_u); undefined: the global generator.
  torch::Tensor seeds;
};

/// One embodiment's mini-batch.
struct EmbodimentBatch {
  std::string embodiment;  // "robot", "human", ...
  torch::Tensor ego;       // [B, 3, H, W] float RGB in [0, 1]
  torch::Tensor wrist;     // [B, 2, 3, H, W] (left, right) or undefined (humans)
  torch::Tensor proprio;   // [B, d_p] normalised
  torch::Tensor actions;   // [B, k, d_a] normalised action chunk (ego-camera frame at t)
  /// [B, d_a] float, 1 where a dimension is supervised, 0 for an arm that is idle or untracked
  /// over the chunk (io/episode.h `tracked`); undefined: all supervised.
  torch::Tensor action_mask;
  /// The flow-matching draws of each sample (model/action_head.h): u [B] ~ U(0, 1), mapped to
  /// tau, and eps [B, k, d_a] ~ N(0, 1). The loader draws them per sample from the sample's own
  /// seed, so a batch split across ranks trains on the draws one process would; undefined: the
  /// head draws them from the global generator.
  torch::Tensor flow_u, flow_eps;
  /// [B] int64: each sample's seed for what the model draws itself in training (the trunk's
  /// dropout and drop-path, model/draws.h), the loader's, per sample, like flow_u; read on the
  /// CPU. Undefined: the global generator.
  torch::Tensor seeds;
  WorldTarget world;

  int64_t size() const { return ego.size(0); }
};

/// Calls f on every defined tensor of the batch, the world target's included (each is [B, ...]).
template <typename F>
void for_each_tensor(EmbodimentBatch& b, F&& f) {
  for (torch::Tensor* t : {&b.ego, &b.wrist, &b.proprio, &b.actions, &b.action_mask, &b.flow_u, &b.flow_eps,
                           &b.seeds, &b.world.target, &b.world.valid, &b.world.query_uv, &b.world.query_xyz,
                           &b.world.point_mask, &b.world.query_part, &b.world.seeds}) {
    if (t->defined()) f(*t);
  }
}

/// Moves every tensor of the batch to `device` (a no-op on the CPU). The draws' seeds stay
/// where they are: they are read on the CPU.
inline void to_device(EmbodimentBatch& b, const torch::Device& device, bool non_blocking = false) {
  if (device.is_cpu()) return;
  for_each_tensor(b, [&](torch::Tensor& t) {
    if (&t != &b.seeds && &t != &b.world.seeds) t = t.to(device, non_blocking);
  });
}

/// Samples [start, start + length) of the batch: views, no copies.
inline EmbodimentBatch slice_batch(const EmbodimentBatch& b, int64_t start, int64_t length) {
  EmbodimentBatch out = b;
  for_each_tensor(out, [&](torch::Tensor& t) { t = t.narrow(0, start, length); });
  return out;
}

/// Loss terms by name: "action/<emb>", "world/<emb>", "total/<emb>", "action", "world", "total".
using LossTerms = std::map<std::string, torch::Tensor>;

}  // namespace egowam::model
