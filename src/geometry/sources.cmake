egowam_library(egowam_geometry
  SOURCES src/geometry/grasp_frame.cpp src/geometry/interpolate.cpp src/geometry/quaternion.cpp
          src/geometry/rotation.cpp src/geometry/se3.cpp
  DEPS egowam_core Eigen3::Eigen)
