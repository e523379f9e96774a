# Orchestration: the controlled study, the data demo, encoder pretraining.
egowam_library(egowam_pipeline TORCH
  SOURCES src/pipeline/encoders/encoders.cpp src/pipeline/encoders/vae_encoder.cpp src/pipeline/encoders/dino_encoder.cpp
          src/pipeline/info.cpp
  PLAIN src/pipeline/demo.cpp src/pipeline/study/plan.cpp src/pipeline/study/stages.cpp
        src/pipeline/study/report.cpp src/pipeline/study/findings.cpp src/pipeline/study/study.cpp
        src/pipeline/study/jobs.cpp src/pipeline/study/slurm.cpp
  DEPS egowam_analysis)
