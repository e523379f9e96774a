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
# Mesa's libLLVM ahead of LibTorch's exported copy of LLVM (cmake/llvm_ahead_of_torch.cmake).
if(EGOWAM_LLVM_AHEAD)
  target_link_options(egowam_sim INTERFACE "SHELL:-Wl,--push-state,--no-as-needed ${EGOWAM_LLVM_AHEAD} -Wl,--pop-state")
endif()
