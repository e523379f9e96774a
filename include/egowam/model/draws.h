#pragma once
// Dropout and stochastic depth drawn per sample. With `seeds` ([B] int64, one per sample: the
// loader's EmbodimentBatch::seeds) sample b's mask at a draw site depends on (seeds[b], site)
// alone, not on the batch it sits in, the thread or the global generator: a batch cut into
// shards or split across ranks drops what the whole batch would. Without seeds, or on a device
// other than the CPU, the masks come from the device's generator (torch::dropout's way).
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

}  // namespace egowam::model
