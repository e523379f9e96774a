#pragma once
// An off-screen OpenGL context for MuJoCo's renderer, through one of two platforms loaded at run
// time (dlopen; egowam links neither):
//   osmesa  Mesa's OSMesa (libOSMesa.so.8): llvmpipe on the CPU, no display. Debian 12 has it;
//           Mesa removed it in 25.1, so newer distributions (Debian forky) do not.
//   egl     EGL (libEGL.so.1, glvnd) with no surface: an EGL device where the driver lists one (an
//           NVIDIA GPU, or Mesa's software device), else Mesa's surfaceless platform (llvmpipe).
// One platform per process, chosen at the first context: EGOWAM_GL=osmesa|egl, else MUJOCO_GL
// (MuJoCo's own variable) where it names one of these, else OSMesa where libOSMesa loads, else EGL.
// MuJoCo loads its GL functions once per process through that platform's GetProcAddress, which
// is why the platform cannot change once chosen.
#include <memory>
#include <string>

namespace egowam::sim {

/// The process's GL platform, "osmesa" or "egl" (chosen, and its library loaded, on the first call).
/// Throws egowam::Error, naming the variable and its value, on an unknown EGOWAM_GL, or where the
/// platform's library does not load.
const std::string& gl_platform();

/// One GL context, current on the calling thread between make_current() and release().
class GlContext {
 public:
  /// `width` x `height`: the largest image rendered (OSMesa draws into a buffer that large;
  /// EGL needs none: MuJoCo renders into a framebuffer object of its own).
  GlContext(int width, int height);
  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  int width() const;
  int height() const;
  void make_current();
  /// Leaves no context current on this thread (EGL: another thread may then make it current).
  void release();
  /// "<platform>: <GL_RENDERER>", e.g. "osmesa: llvmpipe (LLVM 15.0.6, 256 bits)"; current on return.
  std::string describe();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace egowam::sim
