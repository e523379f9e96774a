egowam_add_test(core
  tests/core/config_test.cpp
  tests/core/fs_test.cpp
  tests/core/log_test.cpp
  tests/core/prefetch_test.cpp)
