#pragma once
// A linear layer whose CPU float products go through oneDNN (MKL-DNN, inside LibTorch) instead
// of the BLAS that LibTorch's own linear calls. On this project's CPUs oneDNN's JIT GEMM is
// ~1.9x Debian's OpenBLAS sgemm at large sizes (217 vs 114 GFLOP/s per thread, 1024^3) and
// 1.4-1.8x at the trunk's and heads' shapes, forward and backward; below a size bound its fixed
// cost (~20-40 us a call) loses, so small products stay on BLAS. Same parameters ("weight",
// "bias"), initialisation and checkpoints as torch::nn::Linear; autograd flows through
// to_mkldnn / mkldnn_linear / to_dense, whose backward LibTorch defines.
#include <torch/torch.h>

namespace egowam::model {

/// Which GEMM a Dense layer uses on CPU float tensors.
enum class DenseBackend {
  kAuto,    // oneDNN when the product is large enough (dense_onednn_min_work), else BLAS
  kBlas,    // always LibTorch's linear (BLAS): the reference, for A/B
  kOneDnn,  // always oneDNN where it applies (CPU, float32, LibTorch built with it)
};

/// Process-wide; bench model's --linear sets it. Default kAuto.
void set_dense_backend(DenseBackend backend);
DenseBackend dense_backend();
/// "auto" | "blas" | "onednn"; anything else is a one-line error naming the value.
DenseBackend parse_dense_backend(const std::string& name);

/// Multiply-adds (rows x in x out) from which kAuto takes oneDNN (2^24, from the sweep in
/// bench/RESULTS.md: the break-even lies between 2^21 and 2^23 at one thread, 2^23 and 2^24 at two).
int64_t dense_onednn_min_work();

/// y = x W^T + b over the last dimension of x (any leading dimensions), as torch's linear.
torch::Tensor dense_forward(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias);

class DenseImpl : public torch::nn::LinearImpl {
 public:
  using torch::nn::LinearImpl::LinearImpl;
  torch::Tensor forward(const torch::Tensor& x) { return dense_forward(x, weight, bias); }
};
TORCH_MODULE(Dense);

}  // namespace egowam::model
