#pragma once
// Off-screen rendering of a MuJoCo model through OSMesa or EGL (no display; src/sim/gl_context.h
// says which platform a process uses: EGOWAM_GL).
#include <mujoco/mujoco.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace egowam::sim {

class GlContext;

/// The GL platform and renderer this process renders with, e.g. "osmesa: llvmpipe (LLVM 15.0.6,
/// 256 bits)" (chooses the platform if no renderer has yet, src/sim/gl_context.h).
std::string render_platform();

/// GL contexts kept from renderers destroyed, for the next renderer of the same size (a new
/// context costs ~10 % of an evaluation episode); at most 16 are kept.
size_t spare_gl_contexts();

/// One GL context plus MuJoCo's render context and scene for one model.
/// Images come back top row first (MuJoCo reads bottom-up; rows are flipped here).
class Renderer {
 public:
  /// `max_width`/`max_height` bound every later render (the model's off-screen buffer
  /// must be at least this large: visual/global offwidth, offheight).
  Renderer(const mjModel* model, int max_width, int max_height);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Renders fixed camera `camera_id` at width x height.
  /// rgb: [H, W, 3] uint8 (resized to fit). depth (optional): [H, W] metres along the
  /// optical axis, +inf where nothing was hit.
  void render(const mjData* data, int camera_id, int width, int height, std::vector<uint8_t>& rgb,
              std::vector<float>* depth = nullptr);

 private:
  std::unique_ptr<GlContext> gl_;
  const mjModel* model_;
  int max_width_, max_height_;
  mjvScene scene_;
  mjrContext context_;
  mjvOption option_;
  std::vector<uint8_t> rgb_flipped_;
  std::vector<float> depth_raw_;
};

}  // namespace egowam::sim
