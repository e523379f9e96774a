# MuJoCo simulator: scenes, embodiments, tasks, demonstrators, recording. Plain C++ (no torch).
egowam_library(egowam_sim
  SOURCES src/sim/mujoco_handle.cpp src/sim/gl_context.cpp src/sim/renderer.cpp src/sim/scene.cpp src/sim/kinematics.cpp
          src/sim/world.cpp src/sim/robot.cpp src/sim/human.cpp src/sim/tasks/task.cpp
          src/sim/tasks/cup_on_saucer.cpp src/sim/tasks/bag_grocery.cpp src/sim/demonstrators/trajectory.cpp
          src/sim/demonstrators/demo_common.cpp src/sim/demonstrators/cup_on_saucer_demo.cpp
          src/sim/demonstrators/bag_grocery_demo.cpp src/sim/simulation.cpp src/sim/tracks.cpp
          src/sim/recorder.cpp src/sim/env.cpp src/sim/collect.cpp src/sim/replay.cpp src/sim/bench.cpp
  DEPS egowam_io mujoco::mujoco ${CMAKE_DL_LIBS}
  INCLUDES ${EGL_INCLUDE_DIR})
# Where Mesa's DRI drivers are (src/sim/gl_context.cpp opens llvmpipe's itself where a LibTorch
# exports LLVM).
set_source_files_properties(src/sim/gl_context.cpp PROPERTIES
  COMPILE_DEFINITIONS "EGOWAM_DRI_DIR=\"/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/dri\"")
