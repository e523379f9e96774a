egowam_add_test(sim
  tests/sim/kinematics_test.cpp
  tests/sim/recorder_test.cpp
  tests/sim/tracks_test.cpp
  tests/sim/env_test.cpp
  tests/sim/bag_grocery_test.cpp
  tests/sim/grasp_probe.cpp
  tests/sim/human_test.cpp)

# Demonstrator success over 20 seeds per demonstrator, and grasp-frame agreement between the
# embodiments over 20 seeds, take minutes on a small CPU: their own executable, labelled
# `slow` (not part of the `unit` CI run).
add_executable(egowam_test_sim_slow tests/sim/demonstrator_test.cpp tests/sim/grasp_probe.cpp
               tests/sim/human_alignment_test.cpp)
target_link_libraries(egowam_test_sim_slow PRIVATE egowam GTest::gtest GTest::gtest_main)
target_include_directories(egowam_test_sim_slow PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_precompile_headers(egowam_test_sim_slow REUSE_FROM egowam_test_pch)
set_target_properties(egowam_test_sim_slow PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
gtest_discover_tests(egowam_test_sim_slow PROPERTIES LABELS slow DISCOVERY_TIMEOUT 60
                     WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
