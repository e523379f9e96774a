list(APPEND EGOWAM_SOURCES
  src/targets/flow3d.cpp)
list(APPEND EGOWAM_TORCH_SOURCES
  src/targets/vit.cpp
  src/targets/frames.cpp
  src/targets/pixel_vae.cpp
  src/targets/pretrain.cpp
  src/targets/cache.cpp
  src/targets/viz.cpp
  src/targets/picture.cpp)
list(APPEND EGOWAM_CLI_SOURCES
  tools/egowam/verbs_targets.cpp)
