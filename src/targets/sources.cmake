egowam_library(egowam_targets TORCH
  SOURCES src/targets/vit.cpp src/targets/frames.cpp src/targets/pixel_vae.cpp src/targets/cache.cpp
          src/targets/viz.cpp src/targets/picture.cpp
  PLAIN src/targets/flow3d.cpp
  DEPS egowam_data egowam_io_torch)
