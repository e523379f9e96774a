list(APPEND EGOWAM_SOURCES
  src/data/action_chunk.cpp
  src/data/bench.cpp
  src/data/normalizer.cpp
  src/data/quantile.cpp
  src/data/relabel.cpp
  src/data/stats.cpp)
list(APPEND EGOWAM_CLI_SOURCES
  tools/egowam/verbs_data.cpp)
# Dataset folders (manifest.json) and the synthetic episode generator (io helper).
list(APPEND EGOWAM_SOURCES
  src/data/dataset.cpp
  src/data/synthetic.cpp)
