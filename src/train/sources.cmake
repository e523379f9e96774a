egowam_library(egowam_train TORCH
  SOURCES src/train/loader.cpp src/train/trainer.cpp src/train/process_group.cpp src/train/validation.cpp
  PLAIN src/train/metrics_log.cpp src/train/run_dir.cpp src/train/loader_options.cpp
        src/train/provenance.cpp src/train/distributed.cpp src/train/bench.cpp
  DEPS egowam_model)
