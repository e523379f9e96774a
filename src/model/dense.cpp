#include "egowam/model/dense.h"

#include <omp.h>

#include <algorithm>
#include <atomic>

#include "egowam/core/error.h"
#include "egowam/model/parallel.h"

#ifndef _OPENMP
#error "src/model/dense.cpp must be compiled with OpenMP (src/model/sources.cmake): the GEMM shares out its columns"
#endif

// oneDNN's public row-major sgemm (libdnnl.so.2, the oneDNN Debian's LibTorch links; declared here
// because Debian ships its header only in libdnnl-dev). Weak: where no libdnnl is loaded (a wheel's
// LibTorch carries oneDNN inside with its symbols hidden) it stays null and kAuto falls back.
extern "C" int dnnl_sgemm(char transa, char transb, int64_t m, int64_t n, int64_t k, float alpha, const float* a,
                          int64_t lda, const float* b, int64_t ldb, float beta, float* c, int64_t ldc)
    __attribute__((weak));

namespace egowam::model {
namespace {

// Row-major C [m, n] = op(A) op(B) + beta C through dnnl_sgemm; ta / tb: 'N' or 'T'.
// oneDNN threads a product itself, but on two threads a 100 x 1024 x 256 product took as long as
// on one (311 vs 314 us; bench/RESULTS.md, session 17): below 1024 rows the columns of C are
// shared out instead, one single-threaded call per thread (164 us). Products under 2^17
// multiply-adds run on one thread: a parallel region costs more than they do.
void gemm(char ta, char tb, int64_t m, int64_t n, int64_t k, const float* a, int64_t lda, const float* b, int64_t ldb,
          float beta, float* c, int64_t ldc) {
  auto call = [&](int64_t c0, int64_t c1) {
    const float* bj = tb == 'T' ? b + c0 * ldb : b + c0;  // columns c0.. of op(B)
    const int status = dnnl_sgemm(ta, tb, m, c1 - c0, k, 1.0f, a, lda, bj, ldb, beta, c + c0, ldc);
    TORCH_CHECK(status == 0, "dnnl_sgemm failed with status ", status, " on a ", m, " x ", k, " x ", n, " product");
  };
  const int threads = omp_in_parallel() ? 1 : omp_get_max_threads();
  if (threads == 1 || m * n * k < (int64_t{1} << 17)) {
    IntraOpThreads one(1);
    call(0, n);
    return;
  }
  if (m >= 1024 || n < 16 * threads) {
    call(0, n);
    return;
  }
  const int64_t per = (n / threads + 15) / 16 * 16;  // whole 16-column blocks
#pragma omp parallel num_threads(threads)
  {
    const int64_t c0 = std::min<int64_t>(n, omp_get_thread_num() * per);
    const int64_t c1 = omp_get_thread_num() == threads - 1 ? n : std::min<int64_t>(n, c0 + per);
    if (c1 > c0) call(c0, c1);
  }
}

// y [rows, out] = x [rows, in] W^T + b, x and W contiguous.
torch::Tensor gemm_forward(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  const int64_t rows = x.size(0), in = x.size(1), out = weight.size(0);
  // A fresh output (bias.expand(..).contiguous() of one row is the bias itself, which the GEMM
  // would then accumulate into).
  auto y = torch::empty({rows, out}, x.options());
  if (bias.defined()) y.copy_(bias.expand({rows, out}));
  gemm('N', 'T', rows, out, in, x.data_ptr<float>(), in, weight.data_ptr<float>(), in, bias.defined() ? 1.0f : 0.0f,
       y.data_ptr<float>(), out);
  return y;
}

// The same as an autograd function: dx = dy W and dW = dy^T x through the same GEMM. Two arities,
// with and without a bias (LibTorch 1.13's apply takes no undefined inputs).
struct GemmLinear : torch::autograd::Function<GemmLinear> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& weight, const torch::Tensor& bias) {
    ctx->save_for_backward({x, weight});
    ctx->saved_data["bias"] = bias.defined();
    return gemm_forward(x, weight, bias);
  }
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& weight) {
    return forward(ctx, x, weight, torch::Tensor());
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto &x = saved[0], &weight = saved[1];
    const int64_t rows = x.size(0), in = x.size(1), out = weight.size(0);
    auto dy = grads[0].contiguous();  // [rows, out]
    torch::Tensor dx, dw;
    if (ctx->needs_input_grad(0)) {
      dx = torch::empty({rows, in}, x.options());
      gemm('N', 'N', rows, in, out, dy.data_ptr<float>(), out, weight.data_ptr<float>(), in, 0.0f, dx.data_ptr<float>(), in);
    }
    if (ctx->needs_input_grad(1)) {
      dw = torch::empty({out, in}, x.options());
      gemm('T', 'N', out, in, rows, dy.data_ptr<float>(), out, x.data_ptr<float>(), in, 0.0f, dw.data_ptr<float>(), in);
    }
    torch::autograd::variable_list result{dx, dw};
    if (ctx->saved_data["bias"].toBool()) result.push_back(ctx->needs_input_grad(2) ? dy.sum(0) : torch::Tensor());
    return result;
  }
};

}  // namespace

bool dense_gemm_available() { return dnnl_sgemm != nullptr; }

int64_t dense_onednn_min_work() { return int64_t{1} << 24; }

torch::Tensor dense_forward(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  const DenseBackend backend = kernels().dense;
  const int64_t in = weight.size(1), out = weight.size(0);
  const bool eligible = backend != DenseBackend::kBlas && x.device().is_cpu() && x.scalar_type() == torch::kFloat &&
                        weight.scalar_type() == torch::kFloat && weight.is_contiguous() && x.dim() >= 1 &&
                        x.size(-1) == in && (!bias.defined() || bias.scalar_type() == torch::kFloat);
  if (!eligible) return torch::nn::functional::linear(x, weight, bias);
  const int64_t rows = x.numel() / std::max<int64_t>(in, 1);
  if (rows == 0) return torch::nn::functional::linear(x, weight, bias);
  auto sizes = x.sizes().vec();
  sizes.back() = out;
  const bool gemm = dense_gemm_available() && (backend == DenseBackend::kGemm || backend == DenseBackend::kAuto);
  if (!gemm && backend == DenseBackend::kGemm)
    fail("linear backend 'gemm': no oneDNN sgemm (libdnnl) is loaded in this process");
  if (!gemm && (!at::hasMKLDNN() || (backend == DenseBackend::kAuto && rows * in * out < dense_onednn_min_work())))
    return torch::nn::functional::linear(x, weight, bias);
  auto x2 = x.reshape({rows, in}).contiguous();  // [rows, in]
  const bool graph = torch::GradMode::is_enabled() &&
                     (x.requires_grad() || weight.requires_grad() || (bias.defined() && bias.requires_grad()));
  auto y = !gemm           ? at::mkldnn_linear(x2.to_mkldnn(), weight, bias).to_dense()
           : !graph         ? gemm_forward(x2, weight, bias)
           : bias.defined() ? GemmLinear::apply(x2, weight, bias)
                            : GemmLinear::apply(x2, weight);  // [rows, out]
  return y.view(sizes);
}

}  // namespace egowam::model
