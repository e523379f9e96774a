# Importers and exporters of real data (Aria MPS recordings, robot logs, tracker outputs, EgoVerse
# Zarr episodes, LeRobot datasets): above the simulator, whose MuJoCo handles compute the robot
# logs' and LeRobot maps' forward kinematics. The formats they read and write stay in io.
egowam_library(egowam_importers
  SOURCES src/importers/hand_resample.cpp src/importers/episode_batch.cpp src/importers/aria_import.cpp
          src/importers/robot_import.cpp src/importers/tracks_import.cpp
          src/importers/egoverse_import.cpp src/importers/egoverse_export.cpp
          src/importers/lerobot_import.cpp src/importers/lerobot_export.cpp
  DEPS egowam_sim egowam_run)
