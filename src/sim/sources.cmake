list(APPEND EGOWAM_SOURCES
  src/sim/mujoco_handle.cpp
  src/sim/renderer.cpp
  src/sim/scene.cpp
  src/sim/kinematics.cpp
  src/sim/world.cpp
  src/sim/robot.cpp
  src/sim/human.cpp
  src/sim/tasks/task.cpp
  src/sim/tasks/cup_on_saucer.cpp
  src/sim/tasks/bag_grocery.cpp
  src/sim/demonstrators/trajectory.cpp
  src/sim/demonstrators/demo_common.cpp
  src/sim/demonstrators/cup_on_saucer_demo.cpp
  src/sim/demonstrators/bag_grocery_demo.cpp
  src/sim/simulation.cpp
  src/sim/tracks.cpp
  src/sim/recorder.cpp)
list(APPEND EGOWAM_SOURCES
  src/sim/env.cpp
  src/sim/collect.cpp
  src/sim/replay.cpp
  src/sim/bench.cpp)
list(APPEND EGOWAM_CLI_SOURCES
  tools/egowam/verbs_sim.cpp)
