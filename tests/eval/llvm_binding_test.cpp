// A process that links LibTorch renders as one without it. Some LibTorch builds export a copy of
// LLVM (Debian trixie's 2.6, forky's 2.14); Mesa's llvmpipe then crashed in its first context
// (its LLVM calls bound to LibTorch's copy), and with Mesa's libLLVM linked ahead of LibTorch
// instead, forky's executables aborted at start (both LLVMs registering their options). Mesa is
// now loaded bound to its own LLVM where the process has one already (src/sim/gl_context.cpp).
// The reference image comes from tests/sim/gl_probe.cpp, which links no LibTorch.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "egowam/sim/renderer.h"
#include "egowam/sim/world.h"
#include "gl_probe_run.h"

namespace egowam {
namespace {

TEST(LlvmBinding, AProcessWithLibTorchRendersTheBytesOfOneWithout) {
  // Here first, with LibTorch (and whatever LLVM it exports) loaded: the scene gl_probe draws.
  const std::string platform = sim::render_platform();
  sim::World world(sim::SceneSpec{});
  world.forward();
  std::vector<uint8_t> here;
  world.renderer().render(world.data(), world.camera("ego"), 96, 96, here);
  // The same platform in a process without LibTorch.
  const std::string name = platform.substr(0, platform.find(':'));
  const testing::GlProbe probe = testing::run_gl_probe("EGOWAM_GL=" + name);
  ASSERT_EQ(probe.rc, 0) << probe.output;
  ASSERT_EQ(probe.first.size(), here.size()) << probe.output;
  EXPECT_TRUE(std::equal(here.begin(), here.end(), probe.first.begin()))
      << "with LibTorch: " << platform << "; without: " << probe.platform;
}

}  // namespace
}  // namespace egowam
