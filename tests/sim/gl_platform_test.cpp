// The GL platforms (src/sim/gl_context.h): each renders the same scene, a renderer may move
// between threads, OSMesa and EGL agree where both are Mesa's llvmpipe, and a bad EGOWAM_GL is a
// one-line error. The platform is chosen once per process, so each case runs tests/sim/gl_probe.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <string>
#include <vector>

#include "gl_probe_run.h"

namespace egowam::sim {
namespace {

using Probe = testing::GlProbe;
constexpr size_t kImageBytes = Probe::kImageBytes;

Probe probe(const std::string& environment) { return testing::run_gl_probe(environment); }

double mean_abs_difference(const std::vector<unsigned char>& a, const std::vector<unsigned char>& b) {
  double sum = 0;
  for (size_t i = 0; i < a.size(); ++i) sum += std::abs(int(a[i]) - int(b[i]));
  return sum / static_cast<double>(a.size());
}

// A scene, not a blank: the table, the arms and the floor differ by tens of levels.
void expect_a_scene(const std::vector<unsigned char>& image, const std::string& what) {
  ASSERT_EQ(image.size(), kImageBytes) << what;
  const auto [lo, hi] = std::minmax_element(image.begin(), image.end());
  EXPECT_GT(int(*hi) - int(*lo), 60) << what << ": an image of one colour";
}

// The probe ran on `name` and drew the scene, the same on both threads.
void expect_it_rendered(const Probe& p, const std::string& name) {
  ASSERT_EQ(p.rc, 0) << p.output;
  EXPECT_EQ(p.platform.rfind(name + ": ", 0), 0u) << p.platform;
  expect_a_scene(p.first, name);
  EXPECT_EQ(p.first, p.second) << name << ": the render on a second thread differs";
}

TEST(GlPlatform, EglRendersTheSceneOnAnyThread) {
  const Probe egl = probe("EGOWAM_GL=egl");
  if (egl.rc != 0 && egl.output.find("no EGL display initialises") != std::string::npos)
    GTEST_SKIP() << "no EGL driver here: " << egl.output;
  expect_it_rendered(egl, "egl");
}

TEST(GlPlatform, OsmesaAndEglAgreeOnLlvmpipe) {
  const Probe osmesa = probe("EGOWAM_GL=osmesa");
  if (osmesa.rc != 0 && osmesa.output.find("cannot load libOSMesa") != std::string::npos)
    GTEST_SKIP() << "no OSMesa here (Mesa 25.1 removed it): " << osmesa.output;
  expect_it_rendered(osmesa, "osmesa");
  const Probe egl = probe("EGOWAM_GL=egl");
  expect_it_rendered(egl, "egl");
  if (egl.platform.find("llvmpipe") == std::string::npos)
    GTEST_SKIP() << "EGL renders on " << egl.platform << ", not llvmpipe: no pixel agreement to expect";
  // The same rasteriser behind both: the same bytes (so datasets recorded through OSMesa and
  // through EGL on one Mesa are interchangeable).
  EXPECT_EQ(osmesa.first, egl.first) << osmesa.platform << " vs " << egl.platform << ": mean |difference| "
                                     << mean_abs_difference(osmesa.first, egl.first);
}

TEST(GlPlatform, AnUnknownPlatformIsAOneLineError) {
  const Probe bad = probe("EGOWAM_GL=vulkan");
  EXPECT_EQ(bad.rc, 1) << bad.output;
  EXPECT_NE(bad.output.find("EGOWAM_GL='vulkan' is not a GL platform (osmesa | egl)"), std::string::npos) << bad.output;
  EXPECT_EQ(std::count(bad.output.begin(), bad.output.end(), '\n'), 1) << bad.output;
  // MuJoCo's own variable may name a platform egowam does not use: ignored, not an error.
  const Probe glfw = probe("MUJOCO_GL=glfw");
  EXPECT_EQ(glfw.rc, 0) << glfw.output;
  EXPECT_TRUE(glfw.platform.rfind("osmesa: ", 0) == 0 || glfw.platform.rfind("egl: ", 0) == 0) << glfw.platform;
}

}  // namespace
}  // namespace egowam::sim
