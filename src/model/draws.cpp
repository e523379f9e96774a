#include "egowam/model/draws.h"

#include <cmath>
#include <vector>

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

void check_keep(double keep) {
  TORCH_CHECK(keep > 0 && keep <= 1, "a dropout probability must be in [0, 1), got ", 1 - keep);
}

// Row b's stream starts from mix(seeds[b] ^ mix((site + 1) * golden)); pair j of the row is
// mix(start + (j + 1) * golden), its low 32 bits the pair's first element, its high the second.
// An element is kept where its 32 bits are below keep * 2^32.
std::vector<int64_t> row_starts(const torch::Tensor& seeds, uint64_t site) {
  const auto s = seeds.to(torch::kCPU, torch::kInt64).contiguous();
  const uint64_t site_key = mix((site + 1) * kGolden);
  const int64_t* row_seeds = s.data_ptr<int64_t>();
  std::vector<int64_t> starts(static_cast<size_t>(s.size(0)));
  for (size_t b = 0; b < starts.size(); ++b)
    starts[b] = static_cast<int64_t>(mix(static_cast<uint64_t>(row_seeds[b]) ^ site_key));
  return starts;
}

uint64_t keep_threshold(double keep) { return static_cast<uint64_t>(std::ldexp(keep, 32)); }

// [B, per_row] float: 1 / keep where an element is kept (probability keep), 0 where dropped.
torch::Tensor keep_mask_cpu(const torch::Tensor& seeds, int64_t per_row, double keep, uint64_t site) {
  const auto starts = row_starts(seeds, site);
  const auto rows = static_cast<int64_t>(starts.size());
  auto mask = torch::empty({rows, per_row});
  const uint64_t threshold = keep_threshold(keep);
  const float scale = static_cast<float>(1.0 / keep);
  float* out = mask.data_ptr<float>();
  for (int64_t b = 0; b < rows; ++b) {
    uint64_t state = static_cast<uint64_t>(starts[static_cast<size_t>(b)]);
    float* row = out + b * per_row;
    for (int64_t i = 0; i < per_row; i += 2) {
      const uint64_t z = mix(state += kGolden);
      row[i] = (z & 0xFFFFFFFFULL) < threshold ? scale : 0.0f;
      if (i + 1 < per_row) row[i + 1] = (z >> 32) < threshold ? scale : 0.0f;
    }
  }
  return mask;
}

// The same mask in int64 tensor ops on `device`, so a GPU step has no host loop over elements
// and copies nothing but the B row starts (computed here, as above). int64 products and sums
// wrap as uint64 ones do (two's complement); a logical right shift is an arithmetic one with the
// sign's copies masked off; x < c unsigned is (x ^ 2^63) < (c ^ 2^63) signed.
int64_t bits(uint64_t v) { return static_cast<int64_t>(v); }

torch::Tensor shifted(const torch::Tensor& z, int k) {
  return torch::bitwise_and(torch::bitwise_right_shift(z, k), bits((uint64_t{1} << (64 - k)) - 1));
}

torch::Tensor mixed(torch::Tensor z) {
  z = torch::bitwise_xor(z, shifted(z, 30)).mul_(bits(0xBF58476D1CE4E5B9ULL));
  z = torch::bitwise_xor(z, shifted(z, 27)).mul_(bits(0x94D049BB133111EBULL));
  return torch::bitwise_xor(z, shifted(z, 31));
}

torch::Tensor keep_mask_ops(const torch::Tensor& seeds, int64_t per_row, double keep, uint64_t site,
                            torch::Device device) {
  const auto ints = torch::TensorOptions().dtype(torch::kInt64).device(device);
  auto starts = row_starts(seeds, site);
  const auto rows = static_cast<int64_t>(starts.size());
  const int64_t pairs = (per_row + 1) / 2;
  const auto floats = torch::TensorOptions().dtype(torch::kFloat32).device(device);
  const uint64_t threshold = keep_threshold(keep);
  if (threshold >> 32) return torch::ones({rows, per_row}, floats);  // keep = 1
  // A pageable source: the copy is staged before it returns, so no wait for the device here.
  const auto start = torch::from_blob(starts.data(), {rows, 1}, torch::kInt64).to(device, /*non_blocking=*/true);
  const auto z = mixed(start + torch::arange(1, pairs + 1, ints).mul_(bits(kGolden)));  // [B, pairs]
  constexpr uint64_t kSign = uint64_t{1} << 63;
  const auto low = torch::bitwise_and(z, bits(0xFFFFFFFFULL)) < bits(threshold);
  const auto high = torch::bitwise_xor(z, bits(kSign)) < bits((threshold << 32) ^ kSign);  // (z >> 32) < threshold
  const auto kept = torch::stack({low, high}, 2).view({rows, 2 * pairs}).narrow(1, 0, per_row);
  return torch::where(kept, torch::scalar_tensor(static_cast<float>(1.0 / keep), floats),
                      torch::scalar_tensor(0.0f, floats));
}

torch::Tensor keep_mask(const torch::Tensor& seeds, int64_t per_row, double keep, uint64_t site,
                        torch::Device device) {
  check_keep(keep);
  if (device.is_cpu()) return keep_mask_cpu(seeds, per_row, keep, site);
  return keep_mask_ops(seeds, per_row, keep, site, device);
}

}  // namespace

torch::Tensor keep_mask_by_tensor_ops(const torch::Tensor& seeds, int64_t per_row, double keep, uint64_t site,
                                      torch::Device device) {
  check_keep(keep);
  return keep_mask_ops(seeds, per_row, keep, site, device);
}

torch::Tensor sample_dropout(const torch::Tensor& x, double p, bool training, const torch::Tensor& seeds,
                             uint64_t site) {
  if (!training || p <= 0) return x;
  if (!seeds.defined()) return torch::dropout(x, p, true);
  check_seeds(seeds, x);
  const int64_t rows = x.size(0);
  const int64_t per_row = rows > 0 ? x.numel() / rows : 0;
  return x * keep_mask(seeds, per_row, 1.0 - p, site, x.device()).view(x.sizes()).to(x.scalar_type());
}

torch::Tensor sample_drop_path(const torch::Tensor& branch, double p, bool training, const torch::Tensor& seeds,
                               uint64_t site) {
  if (!training || p <= 0) return branch;
  std::vector<int64_t> shape(static_cast<size_t>(branch.dim()), 1);  // [B, 1, ...]
  shape[0] = branch.size(0);
  const double keep = 1.0 - p;
  if (!seeds.defined()) return branch * (torch::bernoulli(torch::full(shape, keep, branch.options())) / keep);
  check_seeds(seeds, branch);
  return branch * keep_mask(seeds, 1, keep, site, branch.device()).view(shape).to(branch.scalar_type());
}

}  // namespace egowam::model
