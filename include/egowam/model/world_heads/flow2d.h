#pragma once
// `flow2d`: the flow head (world_heads/flow3d.h: queries cross-attending to the trunk's future
// tokens, a velocity on the linear path) over the `flow2d` target, the image-plane motion of the
// query points with the camera's motion left in (targets/kinds/flow2d_target.cpp), two values
// per point in fractions of the image, multiplied by `scale` before the path. The study's
// control for camera-stabilised 3D flow.
#include "egowam/model/world_heads/registry.h"

namespace egowam::model {

/// The `flow2d` head's registry entry (world_heads/registry.h): model.world.flow2d.{points,
/// frequencies, scale}.
WorldHeadEntry flow2d_entry();

}  // namespace egowam::model
