egowam_library(egowam_eval TORCH
  SOURCES src/eval/analysis.cpp
  PLAIN src/eval/bounds.cpp src/eval/effects.cpp src/eval/rollout.cpp
  DEPS egowam_policy egowam_train egowam_sim egowam_serve)
