egowam_add_test(train
  tests/train/metrics_log_test.cpp
  tests/train/schedule_test.cpp
  tests/train/trainer_test.cpp)
