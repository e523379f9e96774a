list(APPEND EGOWAM_SOURCES
  src/eval/bounds.cpp)
list(APPEND EGOWAM_SOURCES
  src/eval/plot.cpp)
list(APPEND EGOWAM_SOURCES
  src/eval/rollout.cpp)
list(APPEND EGOWAM_CLI_SOURCES
  tools/egowam/verbs_eval.cpp
  tools/egowam/verbs_study.cpp)
list(APPEND EGOWAM_SOURCES
  src/eval/study.cpp)
list(APPEND EGOWAM_TORCH_SOURCES
  src/eval/analysis.cpp)
