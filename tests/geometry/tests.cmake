egowam_add_test(geometry
  tests/geometry/grasp_frame_test.cpp
  tests/geometry/interpolate_test.cpp
  tests/geometry/quaternion_test.cpp
  tests/geometry/rotation_test.cpp
  tests/geometry/se3_test.cpp)
