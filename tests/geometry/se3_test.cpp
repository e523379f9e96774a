#include "egowam/geometry/se3.h"

#include <gtest/gtest.h>

#include "egowam/core/error.h"

namespace egowam::geo {
namespace {

TEST(SE3, ComposeInverseRelative) {
  const SE3 T_world_a(rot_z(0.5), Eigen::Vector3d(1, 2, 3));
  const SE3 T_a_b(rot_x(-0.3) * rot_y(0.2), Eigen::Vector3d(-0.5, 0.1, 0.7));
  const SE3 T_world_b = T_world_a * T_a_b;
  const Eigen::Vector3d p_b(0.3, -0.2, 0.9);
  // Composition agrees with applying one transform after the other and with 4x4 products.
  EXPECT_TRUE((T_world_b * p_b).isApprox(T_world_a * (T_a_b * p_b), 1e-12));
  EXPECT_TRUE(T_world_b.matrix().isApprox(T_world_a.matrix() * T_a_b.matrix(), 1e-12));
  EXPECT_TRUE((T_world_a.inverse() * T_world_a).matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-12));
  EXPECT_TRUE(T_world_a.inverse().matrix().isApprox(T_world_a.matrix().inverse(), 1e-12));
  EXPECT_TRUE(relative(T_world_a, T_world_b).matrix().isApprox(T_a_b.matrix(), 1e-12));
  EXPECT_NEAR(rotation_distance(T_world_a, T_world_a * SE3(rot_y(0.25), Eigen::Vector3d::Zero())), 0.25, 1e-12);
  EXPECT_NEAR(translation_distance(T_world_a, SE3(rot_x(1), Eigen::Vector3d(1, 2, 4))), 1.0, 1e-12);
}

TEST(SE3, KnownValue) {
  // A camera 1 m above the origin looking down (its x = world x, z = -world z).
  const SE3 T_world_cam(rot_x(M_PI), Eigen::Vector3d(0, 0, 1));
  const Eigen::Vector3d p_cam = T_world_cam.inverse() * Eigen::Vector3d(0.2, 0, 0);
  EXPECT_TRUE(p_cam.isApprox(Eigen::Vector3d(0.2, 0, 1), 1e-12));
}

TEST(SE3, MatrixRoundTripAndValidation) {
  const SE3 T(rot_y(0.7), Eigen::Vector3d(4, 5, 6));
  const Eigen::Matrix4d M = T.matrix();
  EXPECT_TRUE(SE3::from_matrix(M, "m").matrix().isApprox(M));
  EXPECT_TRUE(SE3(T.quat(), T.t).matrix().isApprox(M, 1e-12));

  Eigen::Matrix4d bad = M;
  bad(0, 0) += 0.01;
  try {
    SE3::from_matrix(bad, "file.h5: pose/left/T_world_ee[17]");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("file.h5: pose/left/T_world_ee[17]"), std::string::npos) << e.what();
  }
  Eigen::Matrix4d nan = M;
  nan(1, 3) = NAN;
  EXPECT_THROW(check_pose(nan, "n"), Error);
  Eigen::Matrix4d inf = M;
  inf(2, 2) = INFINITY;
  EXPECT_THROW(check_pose(inf, "i"), Error);
  Eigen::Matrix4d last_row = M;
  last_row(3, 0) = 0.5;
  EXPECT_THROW(check_pose(last_row, "l"), Error);
  // Within tolerance passes.
  Eigen::Matrix4d close = M;
  close(0, 0) += 1e-7;
  EXPECT_NO_THROW(check_pose(close, "c"));
}

TEST(InverseRigid, UndoesTheTransformAndMatchesSE3Inverse) {
  const SE3 T(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(), Eigen::Vector3d(0.3, -1, 2));
  const Eigen::Matrix4d inv = inverse_rigid(T.matrix());
  EXPECT_TRUE((inv * T.matrix()).isApprox(Eigen::Matrix4d::Identity(), 1e-12));
  EXPECT_TRUE(inv.isApprox(T.inverse().matrix(), 1e-12));
}

}  // namespace
}  // namespace egowam::geo
