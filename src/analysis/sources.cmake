# What a trained run learned, read from its held-out data: the trunk embedding's mixing of the
# embodiments, world-head samples, and the world heads' explained variance and shuffled-token gap.
egowam_library(egowam_analysis TORCH
  SOURCES src/analysis/analysis.cpp
  DEPS egowam_train egowam_eval)
