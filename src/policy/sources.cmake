egowam_library(egowam_policy TORCH
  SOURCES src/policy/policy.cpp
  DEPS egowam_model)
