// gl_probe <out.rgb>: renders the default scene's ego camera at 96x96 through the GL platform the
// environment picks (EGOWAM_GL, src/sim/gl_context.h), once on this thread and once on a second
// thread (a renderer moving between threads, as collection workers' do not, but servers may);
// prints the platform on the first line, writes the two images' bytes one after the other.
// Run by tests/sim/gl_platform_test.cpp under each platform: the platform is per process.
#include <cstdio>
#include <fstream>
#include <thread>
#include <vector>

#include "egowam/core/error.h"
#include "egowam/sim/renderer.h"
#include "egowam/sim/world.h"

int main(int argc, char** argv) {
  using namespace egowam;
  if (argc != 2) {
    std::fprintf(stderr, "usage: gl_probe <out.rgb>\n");
    return 2;
  }
  try {
    std::printf("%s\n", sim::render_platform().c_str());
    sim::World world(sim::SceneSpec{});
    world.forward();
    std::vector<uint8_t> first, second;
    world.renderer().render(world.data(), world.camera("ego"), 96, 96, first);
    std::thread([&] { world.renderer().render(world.data(), world.camera("ego"), 96, 96, second); }).join();
    std::ofstream out(argv[1], std::ios::binary);
    out.write(reinterpret_cast<const char*>(first.data()), static_cast<std::streamsize>(first.size()));
    out.write(reinterpret_cast<const char*>(second.data()), static_cast<std::streamsize>(second.size()));
    return out ? 0 : 1;
  } catch (const Error& e) {
    std::fprintf(stderr, "gl_probe: %s\n", e.what());
    return 1;
  }
}
