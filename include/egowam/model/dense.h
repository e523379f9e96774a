#pragma once
// A linear layer whose CPU float products go through oneDNN's JIT GEMM instead of the BLAS that
// LibTorch's own linear calls. On this project's CPUs oneDNN's GEMM is ~1.9x Debian's OpenBLAS
// sgemm at large sizes (217 vs 114 GFLOP/s per thread, 1024^3). Called directly (dnnl_sgemm,
// row-major, forward and backward as one autograd function) it also has no fixed cost: at the
// action head's 100-row products it is 2-2.8x OpenBLAS and 1.7-2.3x oneDNN's inner-product
// primitive (mkldnn_linear), which reorders its input and output every call (~20-40 us) and
// used to lose below ~2^24 multiply-adds. Same parameters ("weight", "bias"), initialisation
// and checkpoints as torch::nn::Linear.
#include <torch/torch.h>

#include "egowam/model/kernels.h"

namespace egowam::model {

/// Whether oneDNN's sgemm (libdnnl.so.2) is loaded in this process (Debian's LibTorch links it).
/// Which GEMM a layer uses is kernels().dense (model/kernels.h).
bool dense_gemm_available();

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
