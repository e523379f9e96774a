# What the model takes from io, data and targets (safetensors, normalisers, chunks, the ViT):
# the whole areas, or in the EGOWAM_SUBSET=model build just these files, which need none of
# HDF5, OpenCV or FFmpeg.
if(EGOWAM_SUBSET STREQUAL "model")
  egowam_library(egowam_model_support TORCH
    SOURCES src/io/safetensors.cpp src/io/state_dict.cpp src/targets/vit.cpp
    PLAIN src/io/npy.cpp src/io/binary_file.cpp src/data/action_chunk.cpp src/data/normalizer.cpp src/data/quantile.cpp
    DEPS egowam_core_torch egowam_geometry)
  set(EGOWAM_MODEL_DEPS egowam_model_support)
else()
  set(EGOWAM_MODEL_DEPS egowam_targets)
endif()
egowam_library(egowam_model TORCH
  SOURCES src/model/attention.cpp src/model/block.cpp src/model/draws.cpp src/model/embedding.cpp src/model/vision_stem.cpp
          src/model/proprio_stem.cpp src/model/trunk.cpp src/model/action_head.cpp src/model/wam.cpp
          src/model/checkpoint.cpp src/model/flat_adamw.cpp src/model/dense.cpp src/model/kernels.cpp src/model/conv.cpp src/model/parallel.cpp src/model/bench.cpp src/model/op_profile.cpp src/model/world_heads/world_head.cpp
          src/model/world_heads/registry.cpp src/model/world_heads/none.cpp src/model/world_heads/pixel_dit.cpp
          src/model/world_heads/dino_ddt.cpp src/model/world_heads/flow3d.cpp src/model/world_heads/flow2d.cpp
  PLAIN src/model/model_config.cpp
  DEPS ${EGOWAM_MODEL_DEPS})
# The BLAS LibTorch links (libblas.so.3): model/attention.cpp calls its sgemm directly.
find_library(EGOWAM_BLAS_LIB NAMES blas)
if(EGOWAM_BLAS_LIB)
  target_link_libraries(egowam_model PUBLIC ${EGOWAM_BLAS_LIB})
endif()
# oneDNN: model/dense.cpp calls its sgemm directly, declared weak, so a LibTorch without a
# separate libdnnl (a wheel's, which carries it inside) builds and falls back. Where LibTorch
# links one, egowam links the same file: the one libtorch_cpu depends on (Debian 12's 1.13:
# libdnnl.so.2; trixie's 2.6: libdnnl.so.3.6, which a search by name did not find).
egowam_loaded_dependency(EGOWAM_TORCH_DNNL "${EGOWAM_TORCH_CPU_LIB}" libdnnl)
if(EGOWAM_TORCH_DNNL)
  target_link_libraries(egowam_model PUBLIC ${EGOWAM_TORCH_DNNL})
  target_compile_definitions(egowam_model PUBLIC EGOWAM_LINKS_DNNL=1)  # the tests then require it
endif()
# at::parallel_for is a header template: its `#pragma omp parallel` only makes threads in files
# compiled with OpenMP (without it every "parallel" loop ran on the calling thread). The files
# that split work over the intra-op threads themselves are compiled with it, against the libgomp
# LibTorch links, and skip the torch PCH, which is built without it.
find_package(OpenMP REQUIRED COMPONENTS CXX)
set(EGOWAM_OPENMP_SOURCES src/model/attention.cpp src/model/parallel.cpp src/model/dense.cpp)
set_source_files_properties(${EGOWAM_OPENMP_SOURCES} PROPERTIES SKIP_PRECOMPILE_HEADERS ON
                            COMPILE_OPTIONS "${OpenMP_CXX_FLAGS}")
# A torch wheel's LibTorch carries its own libgomp (torch/lib/libgomp-<hash>.so.1): the files
# compiled with OpenMP then call that one, so the process holds one OpenMP runtime, not two
# (the intra-op threads and ours would be separate pools). Debian's LibTorch uses the system's.
file(GLOB EGOWAM_TORCH_GOMP "${TORCH_INSTALL_PREFIX}/lib/libgomp*.so*")
if(EGOWAM_TORCH_GOMP)
  list(GET EGOWAM_TORCH_GOMP 0 EGOWAM_TORCH_GOMP)
  message(STATUS "egowam: OpenMP runtime: LibTorch's own ${EGOWAM_TORCH_GOMP}")
  target_link_libraries(egowam_model PUBLIC ${EGOWAM_TORCH_GOMP})
else()
  target_link_libraries(egowam_model PUBLIC ${OpenMP_CXX_LIBRARIES})
endif()
