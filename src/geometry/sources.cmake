list(APPEND EGOWAM_SOURCES
  src/geometry/grasp_frame.cpp
  src/geometry/interpolate.cpp
  src/geometry/quaternion.cpp
  src/geometry/rotation.cpp
  src/geometry/se3.cpp)
