# World targets: encoders (ViT, pixel VAE), frames, the target kinds (one file each under
# kinds/), their cache file format and `prepare`, pictures.
egowam_library(egowam_targets TORCH
  SOURCES src/targets/vit.cpp src/targets/frames.cpp src/targets/pixel_vae.cpp src/targets/viz.cpp
          src/targets/picture.cpp src/targets/kinds/computer_base.cpp src/targets/kinds/flow3d_target.cpp src/targets/kinds/flow2d_target.cpp
          src/targets/kinds/dino_target.cpp src/targets/kinds/pixel_target.cpp
  PLAIN src/targets/flow3d.cpp src/targets/cache.cpp src/targets/prepare.cpp src/targets/target_kind.cpp
  DEPS egowam_data egowam_io_torch egowam_run)
