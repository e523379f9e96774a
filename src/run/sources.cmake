# Run folders (checkpoint layout, the writer's lock), provenance records and artifact identity:
# what train, policy, serve, eval and the study share about runs, without the trainer. Torch-free.
egowam_library(egowam_run
  SOURCES src/run/identity.cpp src/run/provenance.cpp src/run/run_dir.cpp
  DEPS egowam_io)
