#include "egowam/sim/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "egowam/core/error.h"
#include "sim/gl_context.h"

namespace egowam::sim {
namespace {
// Context creation and teardown one at a time: mjr_makeContext loads the process-wide GL
// function table. Rendering itself runs concurrently, each renderer in its own GL context.
std::mutex& context_mutex() {
  static std::mutex m;
  return m;
}

// GL contexts of renderers gone, for the next renderer of the same size: every episode builds
// a scene and a renderer, and a fresh context (llvmpipe's state and the shader variants it
// compiles on first use) cost ~10 % of an evaluation episode. MuJoCo's GL objects are per
// model and are made anew in the reused context (mjr_makeContext). Guarded by context_mutex();
// never destroyed (a context outlives the process's static teardown, which may have unloaded
// the GL library already).
constexpr size_t kSpareContexts = 16;
std::vector<std::unique_ptr<GlContext>>& spare_contexts() {
  static auto* spares = new std::vector<std::unique_ptr<GlContext>>();
  return *spares;
}

// A spare context of this size, current on return; else a new one (current on return too).
std::unique_ptr<GlContext> take_context(int width, int height) {
  auto& spares = spare_contexts();
  for (auto it = spares.begin(); it != spares.end(); ++it) {
    if ((*it)->width() != width || (*it)->height() != height) continue;
    std::unique_ptr<GlContext> gl = std::move(*it);
    spares.erase(it);
    gl->make_current();
    return gl;
  }
  return std::make_unique<GlContext>(width, height);
}
}  // namespace

size_t spare_gl_contexts() {
  std::lock_guard<std::mutex> lock(context_mutex());
  return spare_contexts().size();
}

Renderer::Renderer(const mjModel* model, int max_width, int max_height)
    : model_(model), max_width_(max_width), max_height_(max_height) {
  check(model->vis.global.offwidth >= max_width && model->vis.global.offheight >= max_height,
        "sim: renderer needs an off-screen buffer of ", max_width, "x", max_height, ", model has ",
        model->vis.global.offwidth, "x", model->vis.global.offheight);
  std::lock_guard<std::mutex> lock(context_mutex());
  gl_ = take_context(max_width, max_height);  // current on return
  mjv_defaultScene(&scene_);
  mjr_defaultContext(&context_);
  mjv_defaultOption(&option_);
  mjv_makeScene(model, &scene_, 2000);
  mjr_makeContext(model, &context_, mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, &context_);
  check(context_.currentBuffer == mjFB_OFFSCREEN, "sim: off-screen framebuffer unavailable");
  gl_->release();
}

Renderer::~Renderer() {
  std::lock_guard<std::mutex> lock(context_mutex());
  bool current = true;
  try {
    gl_->make_current();
  } catch (const Error&) {
    // Nothing to throw to from here: MuJoCo's GL objects then go with the context itself.
    current = false;
  }
  mjr_freeContext(&context_);
  mjv_freeScene(&scene_);
  if (!current) return;
  gl_->release();
  auto& spares = spare_contexts();
  if (spares.size() < kSpareContexts) spares.push_back(std::move(gl_));
}

std::string render_platform() {
  // The same for the whole process (one platform, one driver): asked of a 1x1 context once.
  std::lock_guard<std::mutex> lock(context_mutex());
  static std::string described;
  if (described.empty()) {
    GlContext gl(1, 1);
    described = gl.describe();
    gl.release();
  }
  return described;
}

void Renderer::render(const mjData* data, int camera_id, int width, int height, std::vector<uint8_t>& rgb,
                      std::vector<float>* depth) {
  check(width > 0 && height > 0 && width <= max_width_ && height <= max_height_, "sim: render size ", width,
        "x", height, " outside 1..", max_width_, "x", max_height_);
  // Several renderers may live in one thread, and one may move between threads: this one's
  // context is current from here to the end of the call.
  gl_->make_current();
  mjr_setBuffer(mjFB_OFFSCREEN, &context_);
  mjvCamera camera;
  mjv_defaultCamera(&camera);
  camera.type = mjCAMERA_FIXED;
  camera.fixedcamid = camera_id;
  mjv_updateScene(model_, const_cast<mjData*>(data), &option_, nullptr, &camera, mjCAT_ALL, &scene_);
  mjrRect viewport = {0, 0, width, height};
  mjr_render(viewport, &scene_, &context_);
  const size_t pixels = static_cast<size_t>(width) * height;
  rgb_flipped_.resize(pixels * 3);
  if (depth) depth_raw_.resize(pixels);
  mjr_readPixels(rgb_flipped_.data(), depth ? depth_raw_.data() : nullptr, viewport, &context_);
  gl_->release();
  // Flip rows: GL's origin is the bottom-left corner.
  rgb.resize(pixels * 3);
  for (int r = 0; r < height; ++r)
    std::copy_n(rgb_flipped_.data() + static_cast<size_t>(height - 1 - r) * width * 3, width * 3,
                rgb.data() + static_cast<size_t>(r) * width * 3);
  if (depth) {
    // Linearise the [0, 1] z-buffer with the model's clip planes.
    const double extent = model_->stat.extent;
    const double znear = model_->vis.map.znear * extent, zfar = model_->vis.map.zfar * extent;
    depth->resize(pixels);
    for (int r = 0; r < height; ++r)
      for (int c = 0; c < width; ++c) {
        double z = depth_raw_[static_cast<size_t>(height - 1 - r) * width + c];
        (*depth)[static_cast<size_t>(r) * width + c] =
            z >= 1.0 ? std::numeric_limits<float>::infinity()
                     : static_cast<float>(znear / (1.0 - z * (1.0 - znear / zfar)));
      }
  }
}

}  // namespace egowam::sim
