#include "sim/gl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <dlfcn.h>

#include <cstdlib>
#include <cstring>
#include <mutex>
#include <vector>

#include "egowam/core/error.h"

namespace egowam::sim {
namespace {

// OSMesa's entry points, declared here: the header (libosmesa6-dev) is gone where Mesa dropped OSMesa.
using OSMesaContext = struct osmesa_context*;
using OSMesaCreateContextExtFn = OSMesaContext (*)(unsigned format, int depth, int stencil, int accum, OSMesaContext);
using OSMesaMakeCurrentFn = unsigned char (*)(OSMesaContext, void* buffer, unsigned type, int width, int height);
using OSMesaDestroyContextFn = void (*)(OSMesaContext);
using GetProcFn = void* (*)(const char*);
constexpr unsigned kGlRgba = 0x1908, kGlUnsignedByte = 0x1401, kGlRenderer = 0x1F01;

// The platform's library and functions, loaded once. RTLD_GLOBAL: MuJoCo's GL loader looks for
// eglGetProcAddress, then OSMesaGetProcAddress, in the process's global symbols (its glad.c), so
// the platform must be found there; and only one of the two libraries is ever loaded.
struct Platform {
  std::string name;
  bool deep = false;  // Mesa loaded with RTLD_DEEPBIND (a LibTorch in the process exports LLVM)
  void* library = nullptr;
  GetProcFn get_proc = nullptr;
  // OSMesa
  OSMesaCreateContextExtFn osmesa_create = nullptr;
  OSMesaMakeCurrentFn osmesa_make_current = nullptr;
  OSMesaDestroyContextFn osmesa_destroy = nullptr;
  // EGL: one display for every context.
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLConfig config = nullptr;
  std::string display_kind;  // "EGL device 0 of 2", "Mesa's surfaceless display", "the default display"
  PFNEGLCREATECONTEXTPROC egl_create = nullptr;
  PFNEGLMAKECURRENTPROC egl_make_current = nullptr;
  PFNEGLDESTROYCONTEXTPROC egl_destroy = nullptr;
  PFNEGLGETERRORPROC egl_error = nullptr;
  PFNEGLBINDAPIPROC egl_bind_api = nullptr;
  // The bound client API is the calling thread's (OpenGL ES by default): every call that creates,
  // binds or releases a context binds desktop OpenGL first, on whichever thread it runs.
  void bind_opengl() const {
    check(egl_bind_api(EGL_OPENGL_API), "sim: GL platform egl: this EGL has no desktop OpenGL (eglBindAPI failed)");
  }
};

std::string dl_error() {
  const char* e = dlerror();
  return e ? e : "unknown error";
}

template <typename Fn>
Fn symbol(void* library, const char* name, const std::string& file) {
  void* p = dlsym(library, name);
  check(p != nullptr, "sim: ", file, " has no ", name);
  return reinterpret_cast<Fn>(p);
}

// The platform a variable names: EGOWAM_GL, else MUJOCO_GL where it names one of ours; "" for none.
std::string requested_platform() {
  for (const char* var : {"EGOWAM_GL", "MUJOCO_GL"}) {
    const char* value = std::getenv(var);
    if (value == nullptr || *value == '\0') continue;
    const std::string v = value;
    if (v == "osmesa" || v == "egl") return v;
    // MuJoCo's own variable may name platforms egowam does not render through (glfw): ignored.
    check(std::strcmp(var, "MUJOCO_GL") == 0, "sim: ", var, "='", v, "' is not a GL platform (osmesa | egl)");
  }
  return "";
}

void load_osmesa(Platform& p, void* library) {
  const std::string file = "libOSMesa.so.8";
  p.library = library;
  p.get_proc = symbol<GetProcFn>(p.library, "OSMesaGetProcAddress", file);
  p.osmesa_create = symbol<OSMesaCreateContextExtFn>(p.library, "OSMesaCreateContextExt", file);
  p.osmesa_make_current = symbol<OSMesaMakeCurrentFn>(p.library, "OSMesaMakeCurrent", file);
  p.osmesa_destroy = symbol<OSMesaDestroyContextFn>(p.library, "OSMesaDestroyContext", file);
}

bool has_extension(const char* list, const char* name) {
  if (list == nullptr) return false;
  const size_t n = std::strlen(name);
  for (const char* s = std::strstr(list, name); s != nullptr; s = std::strstr(s + n, name))
    if ((s == list || s[-1] == ' ') && (s[n] == ' ' || s[n] == '\0')) return true;
  return false;
}

void load_egl(Platform& p) {
  const std::string file = "libEGL.so.1";
  p.library = dlopen(file.c_str(), RTLD_NOW | RTLD_GLOBAL);
  check(p.library != nullptr, "sim: GL platform egl: cannot load ", file, " (", dl_error(),
        "); install libegl1 and a driver (libegl-mesa0 renders on the CPU)");
  p.get_proc = symbol<GetProcFn>(p.library, "eglGetProcAddress", file);
  auto query_string = symbol<PFNEGLQUERYSTRINGPROC>(p.library, "eglQueryString", file);
  auto get_display = symbol<PFNEGLGETDISPLAYPROC>(p.library, "eglGetDisplay", file);
  auto initialize = symbol<PFNEGLINITIALIZEPROC>(p.library, "eglInitialize", file);
  p.egl_bind_api = symbol<PFNEGLBINDAPIPROC>(p.library, "eglBindAPI", file);
  auto choose_config = symbol<PFNEGLCHOOSECONFIGPROC>(p.library, "eglChooseConfig", file);
  p.egl_create = symbol<PFNEGLCREATECONTEXTPROC>(p.library, "eglCreateContext", file);
  p.egl_make_current = symbol<PFNEGLMAKECURRENTPROC>(p.library, "eglMakeCurrent", file);
  p.egl_destroy = symbol<PFNEGLDESTROYCONTEXTPROC>(p.library, "eglDestroyContext", file);
  p.egl_error = symbol<PFNEGLGETERRORPROC>(p.library, "eglGetError", file);

  // A display with no window system: a device (EGOWAM_EGL_DEVICE, default 0), else Mesa's
  // surfaceless platform, else the default display.
  const char* client = query_string(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  auto platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(p.get_proc("eglGetPlatformDisplayEXT"));
  auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(p.get_proc("eglQueryDevicesEXT"));
  const char* wanted = std::getenv("EGOWAM_EGL_DEVICE");
  auto take = [&](EGLDisplay d, std::string kind) {  // d, where it initialises
    EGLint major = 0, minor = 0;
    if (d == EGL_NO_DISPLAY || !initialize(d, &major, &minor)) return;
    p.display = d;
    p.display_kind = std::move(kind);
  };
  if (platform_display && query_devices && has_extension(client, "EGL_EXT_platform_device")) {
    EGLint count = 0;
    std::vector<EGLDeviceEXT> devices(16);
    if (query_devices(static_cast<EGLint>(devices.size()), devices.data(), &count) && count > 0) {
      int index = 0;
      if (wanted != nullptr && *wanted != '\0') {
        char* end = nullptr;
        const long v = std::strtol(wanted, &end, 10);
        check(*end == '\0' && v >= 0 && v < count, "sim: EGOWAM_EGL_DEVICE='", wanted, "' is not a device index 0..",
              count - 1);
        index = static_cast<int>(v);
      }
      take(platform_display(EGL_PLATFORM_DEVICE_EXT, devices[index], nullptr),
           "EGL device " + std::to_string(index) + " of " + std::to_string(count));
    }
  }
  check(p.display != EGL_NO_DISPLAY || wanted == nullptr || *wanted == '\0', "sim: EGOWAM_EGL_DEVICE='", wanted,
        "' set, but this EGL lists no device that initialises");
  if (p.display == EGL_NO_DISPLAY && platform_display && has_extension(client, "EGL_MESA_platform_surfaceless"))
    take(platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr), "Mesa's surfaceless display");
  if (p.display == EGL_NO_DISPLAY) take(get_display(EGL_DEFAULT_DISPLAY), "the default display");
  check(p.display != EGL_NO_DISPLAY, "sim: GL platform egl: no EGL display initialises (EGL error 0x", std::hex,
        p.egl_error(), "); is a driver installed (libegl-mesa0, or the GPU's)?");
  check(has_extension(query_string(p.display, EGL_EXTENSIONS), "EGL_KHR_surfaceless_context"),
        "sim: GL platform egl: ", p.display_kind, " lacks EGL_KHR_surfaceless_context");
  p.bind_opengl();
  const EGLint attributes[] = {EGL_RED_SIZE, 8, EGL_GREEN_SIZE, 8, EGL_BLUE_SIZE, 8, EGL_ALPHA_SIZE, 8,
                               EGL_DEPTH_SIZE, 24, EGL_STENCIL_SIZE, 8, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
                               EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_NONE};
  EGLint configs = 0;
  check(choose_config(p.display, attributes, &p.config, 1, &configs) && configs > 0,
        "sim: GL platform egl: no RGBA8 config with depth 24 and stencil 8 on ", p.display_kind);
}

// Some LibTorch builds carry a copy of LLVM of their own (the TensorExpr fuser's) and export its
// symbols: Debian trixie's 2.6 and forky's 2.14 export LLVM's C API (pytorch/pytorch#96060,
// #87642). Loaded before Mesa, that copy takes Mesa's calls into LLVM (llvmpipe then crashes in
// its first context: trixie, forky), and a libLLVM linked ahead of LibTorch instead makes the
// two LLVMs register their command-line options twice (forky's LLVM 21: "Option
// 'print-inst-addrs' registered more than once!" at start). Where the process has LLVM's C API
// before Mesa loads, Mesa's libraries that link LLVM are loaded with RTLD_DEEPBIND: their
// references bind within their own dependencies (Mesa's libLLVM) before the process's.
bool foreign_llvm_loaded() { return dlsym(RTLD_DEFAULT, "LLVMCloneModule") != nullptr; }

// Mesa's EGL reaches llvmpipe through libraries glvnd and Mesa open themselves; opened here
// first with RTLD_DEEPBIND, they keep that binding when those open them again. Mesa 24.1 on:
// libEGL_mesa links libgallium-*, which links libLLVM; before: the DRI driver swrast_dri.so.
void preload_mesa_egl_deep() {
  for (const std::string& name : {std::string("libEGL_mesa.so.0"), std::string(EGOWAM_DRI_DIR) + "/swrast_dri.so"})
    dlopen(name.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND);  // absent: nothing to bind
}

Platform& platform() {
  static Platform p;
  static std::once_flag once;
  std::call_once(once, [] {
    Platform loaded;
    loaded.name = requested_platform();
    loaded.deep = foreign_llvm_loaded();
    const int deep = loaded.deep ? RTLD_DEEPBIND : 0;
    // Unnamed: OSMesa where it loads (Debian 12, where every recorded dataset was rendered), else EGL.
    void* osmesa = loaded.name != "egl" ? dlopen("libOSMesa.so.8", RTLD_NOW | RTLD_GLOBAL | deep) : nullptr;
    check(osmesa != nullptr || loaded.name != "osmesa", "sim: EGOWAM_GL/MUJOCO_GL=osmesa: cannot load libOSMesa.so.8 (",
          dl_error(), "); install libosmesa6, or use egl");
    if (osmesa != nullptr) {
      loaded.name = "osmesa";
      load_osmesa(loaded, osmesa);
    } else {
      loaded.name = "egl";
      if (loaded.deep) preload_mesa_egl_deep();
      load_egl(loaded);
    }
    p = std::move(loaded);
  });
  return p;
}

}  // namespace

const std::string& gl_platform() { return platform().name; }

struct GlContext::Impl {
  Platform* platform = nullptr;
  int width = 0, height = 0;
  OSMesaContext osmesa = nullptr;
  std::vector<unsigned char> buffer;  // OSMesa's [H, W, 4] window buffer
  EGLContext egl = EGL_NO_CONTEXT;
};

GlContext::GlContext(int width, int height) : impl_(std::make_unique<Impl>()) {
  Platform& p = platform();
  impl_->platform = &p;
  impl_->width = width;
  impl_->height = height;
  if (p.name == "osmesa") {
    impl_->osmesa = p.osmesa_create(kGlRgba, 24, 8, 0, nullptr);
    check(impl_->osmesa != nullptr, "sim: OSMesaCreateContextExt failed");
    impl_->buffer.resize(static_cast<size_t>(width) * height * 4);
  } else {
    p.bind_opengl();
    impl_->egl = p.egl_create(p.display, p.config, EGL_NO_CONTEXT, nullptr);
    check(impl_->egl != EGL_NO_CONTEXT, "sim: eglCreateContext failed (EGL error 0x", std::hex, p.egl_error(), ")");
  }
  make_current();
}

GlContext::~GlContext() {
  const Platform& p = *impl_->platform;
  if (impl_->osmesa) p.osmesa_destroy(impl_->osmesa);
  if (impl_->egl != EGL_NO_CONTEXT) {
    // Released on this thread (no throwing here); EGL deletes it once no thread has it current.
    p.egl_bind_api(EGL_OPENGL_API);
    p.egl_make_current(p.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    p.egl_destroy(p.display, impl_->egl);
  }
}

int GlContext::width() const { return impl_->width; }
int GlContext::height() const { return impl_->height; }

void GlContext::make_current() {
  const Platform& p = *impl_->platform;
  if (impl_->osmesa) {
    check(p.osmesa_make_current(impl_->osmesa, impl_->buffer.data(), kGlUnsignedByte, impl_->width, impl_->height),
          "sim: OSMesaMakeCurrent failed");
  } else {
    p.bind_opengl();
    check(p.egl_make_current(p.display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl_->egl),
          "sim: eglMakeCurrent failed (EGL error 0x", std::hex, p.egl_error(), ")");
  }
}

void GlContext::release() {
  const Platform& p = *impl_->platform;
  if (impl_->egl != EGL_NO_CONTEXT) {
    p.bind_opengl();
    p.egl_make_current(p.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }
  // OSMesa too: no context stays current on this thread. A context left current here and then
  // taken by another thread (a spare renderer's, sim/renderer.cpp) would be flushed from this
  // thread the next time this thread makes another one current, while the other thread renders
  // into it: an intermittent segfault in libOSMesa (session 27's note). (NULL, NULL) unbinds.
  if (impl_->osmesa) p.osmesa_make_current(nullptr, nullptr, kGlUnsignedByte, 0, 0);
}

std::string GlContext::describe() {
  make_current();
  const Platform& p = *impl_->platform;
  using GetStringFn = const unsigned char* (*)(unsigned);
  auto get_string = reinterpret_cast<GetStringFn>(p.get_proc("glGetString"));
  const unsigned char* renderer = get_string ? get_string(kGlRenderer) : nullptr;
  std::string out = p.name + ": " + (renderer ? reinterpret_cast<const char*>(renderer) : "unknown renderer");
  if (!p.display_kind.empty()) out += ", on " + p.display_kind;
  if (p.deep) out += ", Mesa bound to its own LLVM";
  return out;
}

}  // namespace egowam::sim
