#include "egowam/model/world_heads/flow2d.h"

#include "egowam/core/config.h"
#include "egowam/model/model_config.h"
#include "egowam/model/world_heads/flow3d.h"

namespace egowam::model {
namespace {

// model.world.flow2d.*: query points per sample, Fourier frequencies, the flow's scale (image
// fractions of ~0.05-0.2 per horizon: 10 makes them about unit size).
struct Flow2dHeadOptions : WorldHeadOptions {
  int64_t points = 64, frequencies = 6;
  double scale = 10.0;
};

}  // namespace

WorldHeadEntry flow2d_entry() {
  WorldHeadEntry e;
  e.name = "flow2d";
  e.label = "2D-Flow";
  e.target = "flow2d";
  e.picture = WorldPicture::kFlow;
  e.read_options = [](const Config& config, const WorldSpec&, const std::string& s) {
    auto o = std::make_shared<Flow2dHeadOptions>();
    o->points = config.get<int64_t>("model.world.flow2d.points", o->points);
    o->frequencies = config.get<int64_t>("model.world.flow2d.frequencies", o->frequencies);
    o->scale = config.get<double>("model.world.flow2d.scale", o->scale);
    check_positive(s, "model.world.flow2d.points", o->points);
    check_positive(s, "model.world.flow2d.frequencies", o->frequencies);
    check(o->scale > 0, s, ": config key 'model.world.flow2d.scale' = ", o->scale, " must be positive");
    return std::shared_ptr<const WorldHeadOptions>(o);
  };
  e.queries = [](const WorldSpec& w) { return world_head_options<Flow2dHeadOptions>(w).points; };
  e.make = [](const ModelConfig& config) -> std::shared_ptr<WorldHeadImpl> {
    const auto& w = config.world;
    const auto& o = world_head_options<Flow2dHeadOptions>(w);
    return std::make_shared<Flow3dImpl>(Flow3dOptions(o.points, config.trunk.width)
                                            .width(w.width)
                                            .depth(w.depth)
                                            .heads(w.heads)
                                            .mlp_ratio(w.mlp_ratio)
                                            .frequencies(o.frequencies)
                                            .scale(o.scale)
                                            .dims(2));
  };
  return e;
}

}  // namespace egowam::model
