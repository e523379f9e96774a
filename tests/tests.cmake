# Test executables, one per area (plus the torch part of core and io, and the slow and
# integration sets). Each links only its area's library and what its tests use, so a test of
# a torch-free area (core, geometry, io, data, sim) does not load LibTorch; only torch tests
# compile with the torch + gtest precompiled header. CTest labels: `unit` (fast, behaviour of
# one area), `integration` (whole pipelines: study, policy learning, co-training, resume; run
# by CI too), `slow` (demonstrator statistics; not in CI).
find_package(GTest REQUIRED)
include(GoogleTest)

# main() with a private TMPDIR per test process, compiled once.
add_library(egowam_test_main STATIC tests/test_main.cpp)
target_link_libraries(egowam_test_main PUBLIC GTest::gtest)

# The precompiled <torch/torch.h> + <gtest/gtest.h> of the torch test executables.
add_library(egowam_test_torch_pch OBJECT tests/pch.cpp)
target_link_libraries(egowam_test_torch_pch PRIVATE torch GTest::gtest)
target_precompile_headers(egowam_test_torch_pch PRIVATE <torch/torch.h> <gtest/gtest.h>)

# egowam_add_test(<name> [TORCH] [LABEL <label>] [FILTER <gtest filter>] LIBS <libraries> SOURCES <files>)
# Every test's own time limit: a hang fails that test, not the whole run (the longest, the smoke
# study, takes ~100 s on 2 loaded cores). No test asserts on wall time itself.
set(EGOWAM_TEST_TIMEOUT 900)
function(egowam_add_test name)
  cmake_parse_arguments(T "TORCH" "LABEL;FILTER" "LIBS;SOURCES" ${ARGN})
  set(target egowam_test_${name})
  if(NOT T_LABEL)
    set(T_LABEL unit)
  endif()
  add_executable(${target} ${T_SOURCES})
  target_link_libraries(${target} PRIVATE ${T_LIBS} egowam_test_main)
  target_include_directories(${target} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  if(T_TORCH)
    target_precompile_headers(${target} REUSE_FROM egowam_test_torch_pch)
  endif()
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${target} PROPERTIES LABELS ${T_LABEL} TIMEOUT ${EGOWAM_TEST_TIMEOUT} DISCOVERY_TIMEOUT 60
                       WORKING_DIRECTORY ${CMAKE_BINARY_DIR} TEST_FILTER "${T_FILTER}")
endfunction()

# The model's tests need nothing above the model, except the DINO encoder's (targets, policy).
set(EGOWAM_MODEL_TESTS tests/model/model_config_test.cpp tests/model/action_head_test.cpp tests/model/wam_test.cpp
    tests/model/overfit_test.cpp tests/model/flat_adamw_test.cpp tests/model/dense_test.cpp
    tests/model/parallel_test.cpp tests/model/kernels_test.cpp tests/model/sharded_test.cpp tests/model/draws_test.cpp)
# The model and the policy on a GPU against the CPU (label cuda; every build, the subset's too).
egowam_add_test(cuda_model TORCH LABEL cuda LIBS egowam_policy SOURCES tests/cuda/model_cuda_test.cpp)
# Data-parallel collectives on the device, two ranks of this executable (every build too).
egowam_add_test(cuda_group TORCH LABEL cuda LIBS egowam_train egowam_model SOURCES tests/cuda/group_cuda_test.cpp)
target_include_directories(egowam_test_cuda_group PRIVATE ${CMAKE_SOURCE_DIR}/src)  # train/process_group.h
if(EGOWAM_SUBSET STREQUAL "model")
  egowam_add_test(model TORCH LIBS egowam_model SOURCES ${EGOWAM_MODEL_TESTS})
  return()
endif()

egowam_add_test(core LIBS egowam_core opencv_imgcodecs
  SOURCES tests/core/config_test.cpp tests/core/options_test.cpp tests/core/fs_test.cpp tests/core/log_test.cpp tests/core/prefetch_test.cpp
          tests/core/plot_test.cpp tests/core/schedule_test.cpp)
egowam_add_test(core_torch TORCH LIBS egowam_core_torch SOURCES tests/core/torch_runtime_test.cpp)
egowam_add_test(geometry LIBS egowam_geometry
  SOURCES tests/geometry/grasp_frame_test.cpp tests/geometry/interpolate_test.cpp tests/geometry/quaternion_test.cpp
          tests/geometry/rotation_test.cpp tests/geometry/se3_test.cpp)
# The io tests build their datasets with data's synthetic generator (torch-free).
egowam_add_test(io LIBS egowam_data
  SOURCES tests/io/episode_store_test.cpp tests/io/dataset_test.cpp tests/io/inspect_test.cpp tests/io/npy_test.cpp)
egowam_add_test(io_torch TORCH LIBS egowam_io_torch SOURCES tests/io/safetensors_test.cpp)
egowam_add_test(io_import LIBS egowam_io SOURCES tests/io/import/fisheye_test.cpp)
# The importers: the robot-log importer's tests replay trajectories through the simulator's
# kinematics; EgoVerse Zarr against the Python fixture and reader (tests/io/zarr/), LeRobot
# against its fixtures (tests/io/parquet/), and the binary's exit codes.
egowam_add_test(importers LIBS egowam_importers egowam_data
  SOURCES tests/importers/synthetic_aria.cpp tests/importers/aria_import_test.cpp tests/importers/episode_batch_test.cpp
          tests/importers/robot_import_test.cpp tests/importers/tracks_import_test.cpp)
egowam_add_test(importers_egoverse LIBS egowam_importers SOURCES tests/importers/egoverse_test.cpp)
egowam_add_test(io_parquet LIBS egowam_io SOURCES tests/io/parquet/parquet_test.cpp)
egowam_add_test(io_video LIBS egowam_io SOURCES tests/io/video/video_test.cpp)
egowam_add_test(importers_lerobot LIBS egowam_importers SOURCES tests/importers/lerobot_test.cpp)
foreach(t importers_lerobot importers_egoverse)
  target_compile_definitions(egowam_test_${t} PRIVATE EGOWAM_BINARY="$<TARGET_FILE:egowam_cli>")
  add_dependencies(egowam_test_${t} egowam_cli)
endforeach()
egowam_add_test(data LIBS egowam_data
  SOURCES tests/data/action_chunk_test.cpp tests/data/normalizer_test.cpp tests/data/quantile_test.cpp
          tests/data/stats_test.cpp tests/data/relabel_test.cpp tests/data/synthetic_test.cpp)
egowam_add_test(targets TORCH LIBS egowam_targets
  SOURCES tests/targets/flow3d_test.cpp tests/targets/vit_test.cpp tests/targets/pixel_vae_test.cpp
          tests/targets/cache_test.cpp tests/targets/flow2d_test.cpp)
# bench_presets_test: the harness presets, checked with run::config_differences (not in the subset).
egowam_add_test(model TORCH LIBS egowam_policy SOURCES ${EGOWAM_MODEL_TESTS} tests/model/dino_encoder_test.cpp
          tests/model/bench_presets_test.cpp)
egowam_add_test(train TORCH LIBS egowam_train egowam_policy FILTER "-TrainerTest.Resume*"
  SOURCES tests/train/metrics_log_test.cpp tests/train/trainer_options_test.cpp tests/train/trainer_test.cpp
          tests/train/diagnostics_test.cpp tests/train/ema_test.cpp tests/train/rng_state_test.cpp)
target_include_directories(egowam_test_train PRIVATE ${CMAKE_SOURCE_DIR}/src)  # train/validation.h
# The kill-and-resume comparisons train several runs each: integration, from the same executable.
gtest_discover_tests(egowam_test_train PROPERTIES LABELS integration TIMEOUT ${EGOWAM_TEST_TIMEOUT} DISCOVERY_TIMEOUT 60
                     WORKING_DIRECTORY ${CMAKE_BINARY_DIR} TEST_FILTER "TrainerTest.Resume*")
# Data-parallel training: the environment and the shards in process (unit); whole 2-rank runs
# of the binary on loopback Gloo (integration).
egowam_add_test(train_distributed TORCH LIBS egowam_train FILTER "WorldFromEnvironment.*:DataParallel.TheRanks*"
  SOURCES tests/train/distributed_test.cpp)
gtest_discover_tests(egowam_test_train_distributed PROPERTIES LABELS integration TIMEOUT ${EGOWAM_TEST_TIMEOUT} DISCOVERY_TIMEOUT 60
                     WORKING_DIRECTORY ${CMAKE_BINARY_DIR} TEST_FILTER "DataParallel.*-DataParallel.TheRanks*")
target_compile_definitions(egowam_test_train_distributed PRIVATE EGOWAM_BINARY="$<TARGET_FILE:egowam_cli>"
                           EGOWAM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(egowam_test_train_distributed egowam_cli)
egowam_add_test(policy TORCH LIBS egowam_policy SOURCES tests/policy/policy_test.cpp)
egowam_add_test(sim LIBS egowam_sim egowam_data
  SOURCES tests/sim/kinematics_test.cpp tests/sim/recorder_test.cpp tests/sim/tracks_test.cpp tests/sim/env_test.cpp
          tests/sim/bag_grocery_test.cpp tests/sim/grasp_probe.cpp tests/sim/human_test.cpp tests/sim/replay_test.cpp
          tests/sim/gl_platform_test.cpp)
# One render through the platform EGOWAM_GL names, in a process of its own (gl_platform_test).
add_executable(egowam_gl_probe tests/sim/gl_probe.cpp)
target_link_libraries(egowam_gl_probe PRIVATE egowam_sim)
set_target_properties(egowam_gl_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_compile_definitions(egowam_test_sim PRIVATE EGOWAM_GL_PROBE="$<TARGET_FILE:egowam_gl_probe>")
add_dependencies(egowam_test_sim egowam_gl_probe)
# Demonstrator success over 20 seeds per demonstrator, and grasp-frame agreement between the
# embodiments over 20 seeds, take minutes on a small CPU: `slow`, not part of CI.
egowam_add_test(sim_slow LABEL slow LIBS egowam_sim
  SOURCES tests/sim/demonstrator_test.cpp tests/sim/grasp_probe.cpp tests/sim/human_alignment_test.cpp)
# The serving area: the codec and wire format (no model), then a live server of a smoke
# checkpoint on loopback (C++ and Python clients, concurrency, fuzzing, the CLI verb).
egowam_add_test(serve LIBS egowam_serve SOURCES tests/serve/msgpack_test.cpp tests/serve/protocol_test.cpp)
egowam_add_test(serve_server TORCH LIBS egowam_serve SOURCES tests/serve/server_test.cpp tests/serve/fuzz_test.cpp)
target_compile_definitions(egowam_test_serve_server PRIVATE EGOWAM_CLI="$<TARGET_FILE:egowam_cli>")
add_dependencies(egowam_test_serve_server egowam_cli)
egowam_add_test(run LIBS egowam_run SOURCES tests/run/identity_test.cpp tests/run/provenance_test.cpp tests/run/run_dir_test.cpp)
egowam_add_test(analysis TORCH LIBS egowam_analysis SOURCES tests/analysis/analysis_test.cpp)
egowam_add_test(eval TORCH LIBS egowam_eval SOURCES tests/eval/bounds_test.cpp
          tests/eval/effects_test.cpp tests/eval/rollout_test.cpp tests/eval/rollout_server_test.cpp tests/eval/llvm_binding_test.cpp)
target_compile_definitions(egowam_test_eval PRIVATE EGOWAM_GL_PROBE="$<TARGET_FILE:egowam_gl_probe>")
add_dependencies(egowam_test_eval egowam_gl_probe)
egowam_add_test(pipeline TORCH LIBS egowam_pipeline
  SOURCES tests/pipeline/demo_test.cpp tests/pipeline/pretrain_test.cpp tests/pipeline/findings_test.cpp
          tests/pipeline/jobs_test.cpp tests/pipeline/info_test.cpp)
target_include_directories(egowam_test_pipeline PRIVATE ${CMAKE_SOURCE_DIR}/src)  # the study's private headers
egowam_add_test(integration TORCH LABEL integration LIBS egowam_pipeline egowam_importers
  SOURCES tests/pipeline/study_test.cpp tests/eval/policy_learning_test.cpp tests/importers/cotrain_test.cpp
          tests/importers/synthetic_aria.cpp tests/cli/config_verb_test.cpp)
target_compile_definitions(egowam_test_integration PRIVATE EGOWAM_BINARY="$<TARGET_FILE:egowam_cli>")
target_include_directories(egowam_test_integration PRIVATE ${CMAKE_SOURCE_DIR}/src)  # the study's private headers
add_dependencies(egowam_test_integration egowam_cli)

# The GPU path (label cuda: scripts/device-check.sh runs it; CI's CPU machines do not).
egowam_add_test(cuda TORCH LABEL cuda LIBS egowam_policy egowam_train SOURCES tests/cuda/cuda_test.cpp)

# The policy server and the evaluation do not link the trainer; the run area links no LibTorch.
if(EGOWAM_SUBSET STREQUAL "all")
  add_test(NAME links COMMAND ${CMAKE_COMMAND} -DCLOSURES=${CMAKE_BINARY_DIR}/link_closures.cmake
                                              -P ${CMAKE_SOURCE_DIR}/cmake/check_links.cmake)
  set_tests_properties(links PROPERTIES LABELS unit)
  # ... and the check would see a violation: closures in which they do.
  add_test(NAME links_catches_a_trainer_link COMMAND ${CMAKE_COMMAND}
           -DCLOSURES=${CMAKE_SOURCE_DIR}/tests/layers/closures_with_trainer.cmake -P ${CMAKE_SOURCE_DIR}/cmake/check_links.cmake)
  set_tests_properties(links_catches_a_trainer_link PROPERTIES LABELS unit
                       PASS_REGULAR_EXPRESSION "egowam_serve links egowam_train.*egowam_run links torch")
endif()
# No area includes a header of an area above it.
add_test(NAME layers COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_SOURCE_DIR} -P ${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake)
set_tests_properties(layers PROPERTIES LABELS unit)
# ... and the check would see one: a tree whose core includes model (and sim, policy) fails it.
add_test(NAME layers_catches_upward_include
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_SOURCE_DIR}/tests/layers/upward -P ${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake)
set_tests_properties(layers_catches_upward_include PROPERTIES LABELS unit
                     PASS_REGULAR_EXPRESSION "area 'core' includes 'model'.*area 'sim' includes 'policy'")
# No world representation is named outside its own files and the registries (issue 45).
add_test(NAME representation_names
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_SOURCE_DIR} -P ${CMAKE_SOURCE_DIR}/cmake/check_representation_names.cmake)
set_tests_properties(representation_names PROPERTIES LABELS unit)
# ... and the check would see one: the pipeline naming a kind and its encoder, beside a kind
# and an encoder that name each other (allowed).
add_test(NAME representation_names_catches_a_name
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_SOURCE_DIR}/tests/layers/named
                 -P ${CMAKE_SOURCE_DIR}/cmake/check_representation_names.cmake)
set_tests_properties(representation_names_catches_a_name PROPERTIES LABELS unit WILL_FAIL FALSE
                     PASS_REGULAR_EXPRESSION "stages.cpp:4: names 'pixel'.*stages.cpp:4: names 'vae'.*2 literal")

# The study on a real one-node SLURM (issue 48): the fixture starts the project's own cluster
# (scripts/local-slurm.sh, SLURM_CONF under the build folder) and stops it after; where none can
# start here the tests skip saying why. One test at a time on the cluster.
set(EGOWAM_SLURM_DIR ${CMAKE_BINARY_DIR}/slurm-cluster)
add_test(NAME slurm_cluster_start COMMAND ${CMAKE_SOURCE_DIR}/scripts/local-slurm.sh start ${EGOWAM_SLURM_DIR})
add_test(NAME slurm_cluster_stop COMMAND ${CMAKE_SOURCE_DIR}/scripts/local-slurm.sh stop ${EGOWAM_SLURM_DIR})
set_tests_properties(slurm_cluster_start PROPERTIES FIXTURES_SETUP slurm LABELS slurm)
set_tests_properties(slurm_cluster_stop PROPERTIES FIXTURES_CLEANUP slurm LABELS slurm)
add_executable(egowam_test_slurm tests/pipeline/slurm_test.cpp)
target_link_libraries(egowam_test_slurm PRIVATE egowam_pipeline egowam_test_main)
target_include_directories(egowam_test_slurm PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/tests/..)
target_compile_definitions(egowam_test_slurm PRIVATE EGOWAM_BINARY="$<TARGET_FILE:egowam_cli>")
add_dependencies(egowam_test_slurm egowam_cli)
set_target_properties(egowam_test_slurm PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
gtest_discover_tests(egowam_test_slurm DISCOVERY_TIMEOUT 60 WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
                     PROPERTIES LABELS slurm TIMEOUT ${EGOWAM_TEST_TIMEOUT} FIXTURES_REQUIRED slurm
                     RESOURCE_LOCK slurm ENVIRONMENT EGOWAM_SLURM_DIR=${EGOWAM_SLURM_DIR})
