// A process that links LibTorch and renders through Mesa (OSMesa or EGL, loaded at run time): Mesa's
// LLVM calls must reach Mesa's libLLVM, not the copy of LLVM that some LibTorch builds export
// (cmake/llvm_ahead_of_torch.cmake). Bound to LibTorch's copy, OSMesaCreateContextExt crashes (seen
// with Debian trixie's 2.6).
#include <gtest/gtest.h>

#include <dlfcn.h>

#include <string>

#include "egowam/sim/renderer.h"

namespace egowam {
namespace {

TEST(LlvmBinding, MesasLlvmCallsReachMesasLlvmAndNotLibTorchsCopy) {
  // A context first, so that Mesa (and its libLLVM, where it has one) is loaded.
  const std::string platform = sim::render_platform();
  if (platform.find("llvmpipe") == std::string::npos) GTEST_SKIP() << "renders on " << platform << ", not llvmpipe";
  // One of the C API functions that llvmpipe calls and that trixie's libtorch_cpu also defines.
  // Mesa's references bind to the process's global definition where there is one, else within
  // the libraries Mesa loaded itself (glvnd opens Mesa's EGL driver, and so its libLLVM, locally).
  void* bound = dlsym(RTLD_DEFAULT, "LLVMCloneModule");
  if (bound == nullptr) return;  // no global definition: Mesa's calls reach its own libLLVM
  Dl_info info{};
  ASSERT_NE(dladdr(bound, &info), 0);
  const std::string library = info.dli_fname ? info.dli_fname : "";
  EXPECT_EQ(library.find("libtorch"), std::string::npos)
      << "LLVMCloneModule binds to " << library << ": Mesa would run LibTorch's LLVM";
  EXPECT_NE(library.find("LLVM"), std::string::npos) << library;
}

}  // namespace
}  // namespace egowam
