// A process that links LibTorch renders as one without it. Some LibTorch builds export a copy of
// LLVM (Debian trixie's 2.6, forky's 2.14); Mesa's llvmpipe then crashed in its first context
// (its LLVM calls bound to LibTorch's copy), and with Mesa's libLLVM linked ahead of LibTorch
// instead, forky's executables aborted at start (both LLVMs registering their options). Mesa is
// now loaded bound to its own LLVM where the process has one already (src/sim/gl_context.cpp).
// The reference image comes from tests/sim/gl_probe.cpp, which links no LibTorch.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "egowam/sim/renderer.h"
#include "egowam/sim/world.h"
#include "shell.h"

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
  const std::string path = ::testing::TempDir() + "llvm_binding_probe_" + std::to_string(getpid()) + ".rgb";
  auto [rc, text] = testing::run_command("EGOWAM_GL=" + name + " " + EGOWAM_GL_PROBE + " " + path);
  ASSERT_EQ(rc, 0) << text;
  std::ifstream in(path, std::ios::binary);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::remove(path.c_str());
  ASSERT_EQ(bytes.size(), 2 * here.size()) << text;
  EXPECT_TRUE(std::equal(here.begin(), here.end(), bytes.begin()))
      << "with LibTorch: " << platform << "; without: " << text.substr(0, text.find('\n'));
}

}  // namespace
}  // namespace egowam
