egowam_library(egowam_eval
  SOURCES src/eval/bounds.cpp src/eval/effects.cpp src/eval/rollout.cpp
  DEPS egowam_policy egowam_run egowam_sim egowam_serve)
