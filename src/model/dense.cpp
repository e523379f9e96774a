#include "egowam/model/dense.h"

#include <atomic>

#include "egowam/core/error.h"

namespace egowam::model {
namespace {
std::atomic<DenseBackend> g_backend{DenseBackend::kAuto};
}  // namespace

void set_dense_backend(DenseBackend backend) { g_backend.store(backend); }
DenseBackend dense_backend() { return g_backend.load(); }

DenseBackend parse_dense_backend(const std::string& name) {
  if (name == "auto") return DenseBackend::kAuto;
  if (name == "blas") return DenseBackend::kBlas;
  if (name == "onednn") return DenseBackend::kOneDnn;
  fail("linear backend '", name, "' (auto | blas | onednn)");
}

int64_t dense_onednn_min_work() { return int64_t{1} << 24; }

torch::Tensor dense_forward(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  const auto backend = dense_backend();
  const int64_t in = weight.size(1), out = weight.size(0);
  const bool eligible = backend != DenseBackend::kBlas && x.device().is_cpu() && x.scalar_type() == torch::kFloat &&
                        weight.scalar_type() == torch::kFloat && weight.is_contiguous() && x.dim() >= 1 &&
                        x.size(-1) == in && (!bias.defined() || bias.scalar_type() == torch::kFloat) &&
                        at::hasMKLDNN();
  if (!eligible) return torch::nn::functional::linear(x, weight, bias);
  const int64_t rows = x.numel() / std::max<int64_t>(in, 1);
  if (rows == 0 || (backend == DenseBackend::kAuto && rows * in * out < dense_onednn_min_work()))
    return torch::nn::functional::linear(x, weight, bias);
  auto x2 = x.reshape({rows, in}).contiguous();                      // [rows, in]
  auto y = at::mkldnn_linear(x2.to_mkldnn(), weight, bias).to_dense();  // [rows, out]
  auto sizes = x.sizes().vec();
  sizes.back() = out;
  return y.view(sizes);
}

}  // namespace egowam::model
