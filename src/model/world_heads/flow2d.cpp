#include "egowam/model/world_heads/flow2d.h"

#include "egowam/model/world_heads/flow3d.h"

namespace egowam::model {

// model.world.flow2d.{points, frequencies, scale}; image fractions of ~0.05-0.2 per horizon:
// a scale of 10 makes them about unit size.
WorldHeadEntry flow2d_entry() { return flow_head_entry({"flow2d", "2D-Flow", "flow2d", 2, 10.0}); }

}  // namespace egowam::model
