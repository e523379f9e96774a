if(EGOWAM_SUBSET STREQUAL "model")
  # The subset: the process group and the launcher's environment alone, for the cuda label's
  # data-parallel test (tests/cuda/group_cuda_test.cpp) on a GPU machine.
  egowam_library(egowam_train TORCH SOURCES src/train/process_group.cpp PLAIN src/train/distributed.cpp
    DEPS egowam_core_torch)
else()
  egowam_library(egowam_train TORCH
    SOURCES src/train/loader.cpp src/train/trainer.cpp src/train/process_group.cpp src/train/validation.cpp
            src/train/diagnostics.cpp src/train/ema.cpp src/train/rng_state.cpp
    PLAIN src/train/metrics_log.cpp src/train/loader_options.cpp src/train/distributed.cpp src/train/bench.cpp
    DEPS egowam_model egowam_run)
endif()

# ProcessGroupNCCL for CUDA tensors (train.dist.backend). A CUDA LibTorch carries it (libtorch_cuda);
# its header needs nccl.h, which a torch wheel leaves to the nvidia-nccl wheel's include folder:
# NCCL_INCLUDE_DIR (or the environment's NCCL_INCLUDE_DIR / NCCL_ROOT) points there, and CUDA's own
# include folder is looked in too. auto: on where both are there; on: fail the configure otherwise.
set(EGOWAM_NCCL "auto" CACHE STRING "ProcessGroupNCCL: auto | on | off")
set_property(CACHE EGOWAM_NCCL PROPERTY STRINGS auto on off)
if(NOT EGOWAM_NCCL MATCHES "^(auto|on|off)$")
  message(FATAL_ERROR "egowam: EGOWAM_NCCL='${EGOWAM_NCCL}': expected auto, on or off")
endif()
set(egowam_nccl_why "EGOWAM_NCCL=off")
if(NOT EGOWAM_NCCL STREQUAL "off")
  find_file(EGOWAM_PG_NCCL_HEADER torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp PATHS ${TORCH_INCLUDE_DIRS} NO_DEFAULT_PATH)
  find_path(NCCL_INCLUDE_DIR nccl.h HINTS $ENV{NCCL_INCLUDE_DIR} $ENV{NCCL_ROOT}/include ${CUDAToolkit_INCLUDE_DIRS}
            ${CUDA_INCLUDE_DIRS} /usr/local/cuda/include)
  if(NOT (TARGET torch_cuda OR TORCH_CUDA_LIBRARIES))
    set(egowam_nccl_why "LibTorch ${Torch_VERSION} has no CUDA")
  elseif(NOT EGOWAM_PG_NCCL_HEADER)
    set(egowam_nccl_why "LibTorch's include folders have no ProcessGroupNCCL.hpp")
  elseif(NOT NCCL_INCLUDE_DIR)
    set(egowam_nccl_why "nccl.h not found (set NCCL_INCLUDE_DIR)")
  else()
    set(egowam_nccl_why "")
  endif()
endif()
if(egowam_nccl_why STREQUAL "")
  # process_group.cpp alone: its definitions differ from the shared torch PCH's, so it skips it.
  # nccl_available() is defined there, so the rest of the area needs nothing of this.
  set_source_files_properties(src/train/process_group.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON
                              COMPILE_DEFINITIONS EGOWAM_WITH_NCCL=1)
  # Not the compiler's own folder (Debian's libnccl-dev puts nccl.h in /usr/include): as
  # -isystem /usr/include it would break <cstdlib>'s #include_next <stdlib.h>.
  if(NOT NCCL_INCLUDE_DIR IN_LIST CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES)
    set_source_files_properties(src/train/process_group.cpp PROPERTIES INCLUDE_DIRECTORIES "${NCCL_INCLUDE_DIR}")
  endif()
  message(STATUS "egowam: ProcessGroupNCCL on (nccl.h in ${NCCL_INCLUDE_DIR})")
elseif(EGOWAM_NCCL STREQUAL "on")
  message(FATAL_ERROR "egowam: EGOWAM_NCCL=on, but ${egowam_nccl_why}")
else()
  message(STATUS "egowam: ProcessGroupNCCL off: ${egowam_nccl_why}")
endif()
