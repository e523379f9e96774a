#pragma once
// `none`: behaviour cloning, no world head (its factory returns nullptr).
#include "egowam/model/world_heads/registry.h"

namespace egowam::model {

/// The `none` head's registry entry (world_heads/registry.h).
WorldHeadEntry none_entry();

}  // namespace egowam::model
