// The kernel seam (model/kernels.h): one selection every module reads, its scope, and the
// registered backends `egowam info` lists.
#include "egowam/model/kernels.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "egowam/model/attention.h"
#include "egowam/model/dense.h"
#include "error_message.h"

namespace egowam::model {
namespace {

TEST(Kernels, AScopeSelectsAndRestores) {
  const KernelChoice before = kernels();
  EXPECT_EQ(before.dense, DenseBackend::kAuto);  // what training and evaluation run
  EXPECT_EQ(before.attention, AttentionKernel::kHeads);
  EXPECT_EQ(before.inference, InferenceThreads::kAuto);
  {
    const KernelScope scope({DenseBackend::kBlas, AttentionKernel::kTorch, InferenceThreads::kPerOp});
    EXPECT_EQ(kernels().dense, DenseBackend::kBlas);
    EXPECT_EQ(kernels().attention, AttentionKernel::kTorch);
    EXPECT_EQ(kernels().inference, InferenceThreads::kPerOp);
    {
      const KernelScope inner({DenseBackend::kOneDnn, AttentionKernel::kHeads, InferenceThreads::kPerTask});
      EXPECT_EQ(kernels().dense, DenseBackend::kOneDnn);
    }
    EXPECT_EQ(kernels().dense, DenseBackend::kBlas);
    {
      const KernelScope one(kernels().with(AttentionKernel::kHeads));  // one seam changed, the others kept
      EXPECT_EQ(kernels().dense, DenseBackend::kBlas);
      EXPECT_EQ(kernels().attention, AttentionKernel::kHeads);
      EXPECT_EQ(kernels().inference, InferenceThreads::kPerOp);
    }
  }
  EXPECT_EQ(kernels().dense, before.dense);
  EXPECT_EQ(kernels().attention, before.attention);
  EXPECT_EQ(kernels().inference, before.inference);
}

TEST(Kernels, EverySeamListsItsBackendsWithOneSelected) {
  const KernelScope scope({DenseBackend::kGemm, AttentionKernel::kTorch, InferenceThreads::kPerTask});
  std::map<std::string, std::set<std::string>> names, selected;
  for (const auto& b : kernel_backends()) {
    names[b.seam].insert(b.name);
    if (b.selected) selected[b.seam].insert(b.name);
    EXPECT_FALSE(b.what.empty()) << b.seam << " " << b.name;
    if (b.seam == "dense" && b.name == "gemm") EXPECT_EQ(b.available, dense_gemm_available());
    if (b.seam == "attention" && b.name == "heads") EXPECT_EQ(b.available, attention_blas_available());
    if (b.name == "blas" || b.name == "torch") EXPECT_TRUE(b.available) << "the references always run";
  }
  EXPECT_EQ(names["dense"], (std::set<std::string>{"auto", "blas", "onednn", "gemm"}));
  EXPECT_EQ(names["attention"], (std::set<std::string>{"heads", "torch"}));
  EXPECT_EQ(names["inference"], (std::set<std::string>{"auto", "per-op", "per-task"}));
  EXPECT_EQ(selected["dense"], (std::set<std::string>{"gemm"}));
  EXPECT_EQ(selected["attention"], (std::set<std::string>{"torch"}));
  EXPECT_EQ(selected["inference"], (std::set<std::string>{"per-task"}));
#ifdef EGOWAM_LINKS_DNNL
  EXPECT_TRUE(dense_gemm_available());
#endif
}

TEST(Kernels, FlagValuesParseAndOthersNameTheChoices) {
  EXPECT_EQ(parse_dense_backend("onednn"), DenseBackend::kOneDnn);
  EXPECT_EQ(parse_attention_kernel("torch"), AttentionKernel::kTorch);
  EXPECT_EQ(parse_inference_threads("per-op"), InferenceThreads::kPerOp);
  EXPECT_EQ(testing::error_of([] { parse_dense_backend("mkl"); }),
            "linear backend 'mkl' (auto | blas | onednn | gemm)");
  EXPECT_EQ(testing::error_of([] { parse_attention_kernel("flash"); }), "attention kernel 'flash' (heads | torch)");
  EXPECT_EQ(testing::error_of([] { parse_inference_threads("half"); }),
            "inference threads 'half' (auto | per-op | per-task)");
}

}  // namespace
}  // namespace egowam::model
