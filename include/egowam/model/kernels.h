#pragma once
// The kernel seam: every choice of how the model computes on the CPU, in one place. A module asks
// kernels() which product to use (dense.cpp: the GEMM; attention.cpp: the attention products;
// wam.cpp: how inference spreads over the threads); nothing else holds a kernel setting. The
// backends of each seam are registered with whether this process can run them, and `egowam info`
// lists them. Torch-free header.
#include <string>
#include <vector>

namespace egowam::model {

/// Which GEMM a Dense layer uses on CPU float tensors.
enum class DenseBackend {
  kAuto,    // oneDNN's sgemm where libdnnl is loaded; else mkldnn_linear from
            // dense_onednn_min_work multiply-adds and BLAS below
  kBlas,    // always LibTorch's linear (BLAS): the reference, for A/B
  kOneDnn,  // always oneDNN's inner-product primitive (mkldnn_linear) where it applies
  kGemm,    // always oneDNN's sgemm (an error where no libdnnl is loaded)
};

/// How attention computes its products on CPU float tensors. kHeads: one BLAS call per head and
/// product, the heads over the intra-op threads, forward and backward (attention.cpp), where the
/// BLAS's sgemm is linked and no attention dropout is active; kTorch: LibTorch's matmul /
/// broadcast ops, the reference.
enum class AttentionKernel { kHeads, kTorch };

/// How inference uses the intra-op threads. kPerOp: every op on all the threads (LibTorch's way),
/// the stems one after the other; kPerTask: every op on one thread, and the ego and wrist stems
/// side by side, one thread each; kAuto: kPerTask where a stem's work per image is small enough
/// that splitting each op costs more than it gains (WamImpl::per_task). Training always runs per op.
enum class InferenceThreads { kAuto, kPerOp, kPerTask };

/// One selection of kernels; the defaults are what training, evaluation and serving run.
struct KernelChoice {
  DenseBackend dense = DenseBackend::kAuto;
  AttentionKernel attention = AttentionKernel::kHeads;
  InferenceThreads inference = InferenceThreads::kAuto;

  /// This selection with one seam changed: `KernelScope scope(kernels().with(DenseBackend::kBlas))`.
  KernelChoice with(DenseBackend d) const { return {d, attention, inference}; }
  KernelChoice with(AttentionKernel a) const { return {dense, a, inference}; }
  KernelChoice with(InferenceThreads i) const { return {dense, attention, i}; }
};

/// The process's selection, read by the modules on every call.
KernelChoice kernels();

/// Installs a selection for its lifetime and restores the one before (bench model's --linear,
/// --attention and --inference-threads; A/B tests). Not for two threads at once.
class KernelScope {
 public:
  explicit KernelScope(const KernelChoice& choice);
  ~KernelScope();
  KernelScope(const KernelScope&) = delete;
  KernelScope& operator=(const KernelScope&) = delete;

 private:
  KernelChoice saved_;
};

/// A backend of one seam, as `egowam info` lists it.
struct KernelBackend {
  std::string seam;  // dense | attention | inference
  std::string name;  // the flag value: auto, blas, onednn, gemm; heads, torch; auto, per-op, per-task
  bool available = false;  // this process can run it (its library is loaded)
  bool selected = false;   // kernels() picks it now
  std::string what;        // one line
};
/// Every registered backend, seam by seam.
std::vector<KernelBackend> kernel_backends();

/// The flag values; anything else is a one-line error naming the value and the choices.
DenseBackend parse_dense_backend(const std::string& name);
AttentionKernel parse_attention_kernel(const std::string& name);
InferenceThreads parse_inference_threads(const std::string& name);

}  // namespace egowam::model
