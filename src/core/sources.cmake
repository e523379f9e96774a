egowam_library(egowam_core
  SOURCES src/core/allocator.cpp src/core/config.cpp src/core/config_schema.cpp src/core/fs.cpp src/core/log.cpp src/core/options.cpp src/core/plot.cpp src/core/runtime.cpp
          src/core/subprocess.cpp
          src/core/schedule.cpp
  DEPS ${EGOWAM_YAML_CPP} nlohmann_json::nlohmann_json Threads::Threads)
# The option tables' keys, for the config schema in every binary (cmake/option_keys.cmake).
include(${CMAKE_SOURCE_DIR}/cmake/option_keys.cmake)
target_include_directories(egowam_core PRIVATE ${CMAKE_BINARY_DIR}/generated)
# The runtime calls that need LibTorch (threads, seeding): only torch areas link it.
egowam_library(egowam_core_torch TORCH
  SOURCES src/core/torch_runtime.cpp src/core/device.cpp
  DEPS egowam_core)
