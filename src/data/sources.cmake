egowam_library(egowam_data
  SOURCES src/data/action_chunk.cpp src/data/bench.cpp src/data/episode_bench.cpp src/data/normalizer.cpp
          src/data/quantile.cpp src/data/relabel.cpp src/data/stats.cpp src/data/synthetic.cpp src/data/synthetic_scene.cpp
  DEPS egowam_io)
