#pragma once
// Dropout and stochastic depth drawn per sample. With `seeds` ([B] int64, one per sample: the
// loader's EmbodimentBatch::seeds) sample b's mask at a draw site depends on (seeds[b], site)
// alone, not on the batch it sits in, the thread or the global generator: a batch cut into
// shards or split across ranks drops what the whole batch would, on the CPU and on a GPU alike (a
// GPU draws the same masks with tensor ops). Without seeds the masks come from the device's
// generator (torch::dropout's way).
#include <torch/torch.h>

#include <cstdint>

namespace egowam::model {

/// Draw sites per block (BlockOptions::draw_site): block i's sites are [i * kSitesPerBlock,
/// (i + 1) * kSitesPerBlock).
constexpr uint64_t kSitesPerBlock = 8;

/// x [B, ...] with each element zeroed with probability p and the rest scaled by 1 / (1 - p),
/// in training; x itself otherwise.
torch::Tensor sample_dropout(const torch::Tensor& x, double p, bool training, const torch::Tensor& seeds,
                             uint64_t site);

/// branch [B, ...] with each sample's whole branch zeroed with probability p and the rest scaled
/// by 1 / (1 - p), in training; branch itself otherwise.
torch::Tensor sample_drop_path(const torch::Tensor& branch, double p, bool training, const torch::Tensor& seeds,
                               uint64_t site);

/// The [B, per_row] keep mask (1 / keep or 0) of seeds [B] at `site`, drawn with int64 tensor ops
/// on `device`: what sample_dropout draws off the CPU. On the CPU a plain loop draws the same
/// bits; this is the ops' way there too, for tests that compare the two.
torch::Tensor keep_mask_by_tensor_ops(const torch::Tensor& seeds, int64_t per_row, double keep, uint64_t site,
                                      torch::Device device);

}  // namespace egowam::model
