// A process that links LibTorch and renders through OSMesa: Mesa's LLVM calls must reach Mesa's
// libLLVM, not the copy of LLVM that some LibTorch builds export (cmake/llvm_ahead_of_torch.cmake).
// Bound to LibTorch's copy, OSMesaCreateContextExt crashes (seen with Debian trixie's 2.6).
#include <gtest/gtest.h>

#include <dlfcn.h>

#include <string>

namespace {

TEST(LlvmBinding, MesasLlvmCallsReachMesasLlvmAndNotLibTorchsCopy) {
  // One of the C API functions that llvmpipe calls and that trixie's libtorch_cpu also defines.
  void* bound = dlsym(RTLD_DEFAULT, "LLVMCloneModule");
  if (bound == nullptr) GTEST_SKIP() << "no LLVM in this process (this OSMesa renders without LLVM)";
  Dl_info info{};
  ASSERT_NE(dladdr(bound, &info), 0);
  const std::string library = info.dli_fname ? info.dli_fname : "";
  EXPECT_EQ(library.find("libtorch"), std::string::npos)
      << "LLVMCloneModule binds to " << library << ": Mesa would run LibTorch's LLVM";
  EXPECT_NE(library.find("LLVM"), std::string::npos) << library;
}

}  // namespace
