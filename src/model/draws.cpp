#include "egowam/model/draws.h"

#include <cmath>

namespace egowam::model {
namespace {

constexpr uint64_t kGolden = 0x9E3779B97F4A7C15ULL;

uint64_t mix(uint64_t z) {  // splitmix64's finaliser
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

void check_seeds(const torch::Tensor& seeds, const torch::Tensor& x) {
  TORCH_CHECK(seeds.dim() == 1 && x.dim() >= 1 && seeds.size(0) == x.size(0), "per-sample draw seeds must be [",
              x.dim() >= 1 ? x.size(0) : 0, "], got ", seeds.sizes());
}

// [B, per_row] float: 1 / keep where an element is kept (probability keep), 0 where dropped. Row
// b is a splitmix64 stream from (seeds[b], site), 32 bits an element.
torch::Tensor keep_mask(const torch::Tensor& seeds, int64_t per_row, double keep, uint64_t site) {
  TORCH_CHECK(keep > 0 && keep <= 1, "a dropout probability must be in [0, 1), got ", 1 - keep);
  const auto s = seeds.to(torch::kCPU, torch::kInt64).contiguous();
  const int64_t rows = s.size(0);
  auto mask = torch::empty({rows, per_row});
  const uint64_t threshold = static_cast<uint64_t>(std::ldexp(keep, 32));  // u < threshold: kept
  const float scale = static_cast<float>(1.0 / keep);
  const uint64_t site_key = mix((site + 1) * kGolden);
  const int64_t* row_seeds = s.data_ptr<int64_t>();
  float* out = mask.data_ptr<float>();
  for (int64_t b = 0; b < rows; ++b) {
    uint64_t state = mix(static_cast<uint64_t>(row_seeds[b]) ^ site_key);
    float* row = out + b * per_row;
    for (int64_t i = 0; i < per_row; i += 2) {
      const uint64_t z = mix(state += kGolden);
      row[i] = (z & 0xFFFFFFFFULL) < threshold ? scale : 0.0f;
      if (i + 1 < per_row) row[i + 1] = (z >> 32) < threshold ? scale : 0.0f;
    }
  }
  return mask;
}

}  // namespace

torch::Tensor sample_dropout(const torch::Tensor& x, double p, bool training, const torch::Tensor& seeds,
                             uint64_t site) {
  if (!training || p <= 0) return x;
  if (!seeds.defined() || !x.device().is_cpu()) return torch::dropout(x, p, true);
  check_seeds(seeds, x);
  const int64_t rows = x.size(0);
  const int64_t per_row = rows > 0 ? x.numel() / rows : 0;
  return x * keep_mask(seeds, per_row, 1.0 - p, site).view(x.sizes()).to(x.scalar_type());
}

torch::Tensor sample_drop_path(const torch::Tensor& branch, double p, bool training, const torch::Tensor& seeds,
                               uint64_t site) {
  if (!training || p <= 0) return branch;
  std::vector<int64_t> shape(static_cast<size_t>(branch.dim()), 1);  // [B, 1, ...]
  shape[0] = branch.size(0);
  const double keep = 1.0 - p;
  if (!seeds.defined() || !branch.device().is_cpu())
    return branch * (torch::bernoulli(torch::full(shape, keep, branch.options())) / keep);
  check_seeds(seeds, branch);
  return branch * keep_mask(seeds, 1, keep, site).view(shape).to(branch.scalar_type());
}

}  // namespace egowam::model
