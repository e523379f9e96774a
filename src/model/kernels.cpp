#include "egowam/model/kernels.h"

#include <atomic>
#include <functional>

#include "egowam/core/error.h"
#include "egowam/model/attention.h"
#include "egowam/model/dense.h"

namespace egowam::model {
namespace {

// The selection. Three atomics: a module reads its own seam on every call.
std::atomic<DenseBackend> g_dense{DenseBackend::kAuto};
std::atomic<AttentionKernel> g_attention{AttentionKernel::kHeads};
std::atomic<InferenceThreads> g_inference{InferenceThreads::kAuto};

bool always() { return true; }

template <typename E>
struct Entry {
  const char* name;
  E value;
  std::function<bool()> available;
  const char* what;
};

const std::vector<Entry<DenseBackend>>& dense_entries() {
  static const std::vector<Entry<DenseBackend>> entries = {
      {"auto", DenseBackend::kAuto, always,
       "oneDNN's sgemm where libdnnl is loaded, else mkldnn_linear from 2^24 multiply-adds and BLAS below"},
      {"blas", DenseBackend::kBlas, always, "LibTorch's linear on its BLAS: the reference"},
      {"onednn", DenseBackend::kOneDnn, [] { return at::hasMKLDNN(); }, "oneDNN's inner-product primitive (mkldnn_linear)"},
      {"gemm", DenseBackend::kGemm, dense_gemm_available, "oneDNN's row-major sgemm (libdnnl.so.2) called directly"},
  };
  return entries;
}

const std::vector<Entry<AttentionKernel>>& attention_entries() {
  static const std::vector<Entry<AttentionKernel>> entries = {
      {"heads", AttentionKernel::kHeads, attention_blas_available,
       "one BLAS sgemm per head and product, the heads over the intra-op threads"},
      {"torch", AttentionKernel::kTorch, always, "LibTorch's matmul and softmax: the reference"},
  };
  return entries;
}

const std::vector<Entry<InferenceThreads>>& inference_entries() {
  static const std::vector<Entry<InferenceThreads>> entries = {
      {"auto", InferenceThreads::kAuto, always, "per-task where a stem's work per image is small, else per-op"},
      {"per-op", InferenceThreads::kPerOp, always, "every op on all intra-op threads, the stems one after another"},
      {"per-task", InferenceThreads::kPerTask, always, "every op on one thread, the stems side by side"},
  };
  return entries;
}

template <typename E>
E parse(const std::vector<Entry<E>>& entries, const std::string& name, const char* label) {
  std::string names;
  for (const auto& e : entries) {
    if (name == e.name) return e.value;
    names += (names.empty() ? "" : " | ") + std::string(e.name);
  }
  fail(label, " '", name, "' (", names, ")");
}

template <typename E>
void list(const std::vector<Entry<E>>& entries, const char* seam, E selected, std::vector<KernelBackend>& out) {
  for (const auto& e : entries) out.push_back({seam, e.name, e.available(), e.value == selected, e.what});
}

}  // namespace

KernelChoice kernels() { return {g_dense.load(), g_attention.load(), g_inference.load()}; }

KernelScope::KernelScope(const KernelChoice& choice) : saved_(kernels()) {
  g_dense.store(choice.dense);
  g_attention.store(choice.attention);
  g_inference.store(choice.inference);
}

KernelScope::~KernelScope() {
  g_dense.store(saved_.dense);
  g_attention.store(saved_.attention);
  g_inference.store(saved_.inference);
}

std::vector<KernelBackend> kernel_backends() {
  const KernelChoice now = kernels();
  std::vector<KernelBackend> out;
  list(dense_entries(), "dense", now.dense, out);
  list(attention_entries(), "attention", now.attention, out);
  list(inference_entries(), "inference", now.inference, out);
  return out;
}

DenseBackend parse_dense_backend(const std::string& name) { return parse(dense_entries(), name, "linear backend"); }
AttentionKernel parse_attention_kernel(const std::string& name) {
  return parse(attention_entries(), name, "attention kernel");
}
InferenceThreads parse_inference_threads(const std::string& name) {
  return parse(inference_entries(), name, "inference threads");
}

}  // namespace egowam::model
