egowam_add_test(eval
  tests/eval/analysis_test.cpp
  tests/eval/bounds_test.cpp
  tests/eval/plot_test.cpp
  tests/eval/policy_learning_test.cpp
  tests/eval/study_test.cpp)
