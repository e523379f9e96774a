#include "egowam/geometry/interpolate.h"

#include <gtest/gtest.h>

#include "egowam/geometry/quaternion.h"

namespace egowam::geo {
namespace {

TEST(Slerp, KnownMidpointAndEnds) {
  const Eigen::Quaterniond a = Eigen::Quaterniond::Identity();
  const Eigen::Quaterniond b(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(same_rotation(slerp(a, b, 0.0), a));
  EXPECT_TRUE(same_rotation(slerp(a, b, 1.0), b));
  const Eigen::Quaterniond mid = slerp(a, b, 0.25);
  EXPECT_TRUE(same_rotation(mid, Eigen::Quaterniond(Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitZ())), 1e-12));
  // Constant angular speed: equal alpha steps give equal angles.
  EXPECT_NEAR(quat_angle_between(slerp(a, b, 0.1), slerp(a, b, 0.4)), 0.3, 1e-12);
}

TEST(Slerp, ShortestPathUnderDoubleCover) {
  // b is +170 degrees about z, written with w < 0 (i.e. as -q); the short way from
  // a = +10 degrees goes through 90 degrees, never through the 200-degree path.
  const Eigen::Quaterniond a(Eigen::AngleAxisd(10 * M_PI / 180, Eigen::Vector3d::UnitZ()));
  Eigen::Quaterniond b(Eigen::AngleAxisd(170 * M_PI / 180, Eigen::Vector3d::UnitZ()));
  b.coeffs() = -b.coeffs();
  const Eigen::Quaterniond mid = slerp(a, b, 0.5);
  EXPECT_TRUE(same_rotation(mid, Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ())), 1e-12));
  EXPECT_GE(mid.w(), 0.0);
}

TEST(Slerp, NearlyAntipodalQuaternions) {
  // q and a slightly perturbed -q: the same rotation up to 1e-4 rad, so every interpolant
  // stays within 1e-4 rad of q (the long way would pass a half turn away).
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 1, 0).normalized()));
  Eigen::Quaterniond r = q * Eigen::Quaterniond(Eigen::AngleAxisd(1e-4, Eigen::Vector3d::UnitZ()));
  r.coeffs() = -r.coeffs();
  for (double alpha : {0.0, 0.25, 0.5, 0.75, 1.0}) {
    const Eigen::Quaterniond s = slerp(q, r, alpha);
    EXPECT_NEAR(s.norm(), 1.0, 1e-12);
    EXPECT_NEAR(quat_angle_between(q, s), alpha * 1e-4, 1e-9) << alpha;
  }
  // Exactly antipodal: the same rotation, interpolation is constant.
  Eigen::Quaterniond minus_q = q;
  minus_q.coeffs() = -q.coeffs();
  EXPECT_TRUE(same_rotation(slerp(q, minus_q, 0.5), q, 1e-12));
}

TEST(Slerp, NearlyIdentical) {
  const Eigen::Quaterniond a(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
  const Eigen::Quaterniond b = a * Eigen::Quaterniond(Eigen::AngleAxisd(1e-9, Eigen::Vector3d::UnitY()));
  const Eigen::Quaterniond s = slerp(a, b, 0.5);
  EXPECT_TRUE(s.coeffs().allFinite());
  EXPECT_NEAR(quat_angle_between(a, s), 0.5e-9, 1e-12);
  EXPECT_TRUE(same_rotation(slerp(a, a, 0.7), a, 1e-15));
}

TEST(PoseInterpolation, SlerpRotationLerpTranslation) {
  const SE3 a(rot_z(0.0), Eigen::Vector3d(0, 0, 0));
  const SE3 b(rot_z(1.0), Eigen::Vector3d(2, -4, 6));
  const SE3 m = interpolate(a, b, 0.25);
  EXPECT_TRUE(m.t.isApprox(Eigen::Vector3d(0.5, -1, 1.5), 1e-12));
  EXPECT_TRUE(m.R.isApprox(rot_z(0.25), 1e-12));
  EXPECT_TRUE(interpolate(a, b, 1.0).matrix().isApprox(b.matrix(), 1e-12));
  EXPECT_TRUE(slerp(rot_x(0.2), rot_x(0.6), 0.5).isApprox(rot_x(0.4), 1e-12));
}

TEST(MinJerk, StartsAndEndsAtRestAndClampsOutsideTheUnitInterval) {
  EXPECT_DOUBLE_EQ(min_jerk(0.0), 0.0);
  EXPECT_DOUBLE_EQ(min_jerk(1.0), 1.0);
  EXPECT_DOUBLE_EQ(min_jerk(0.5), 0.5);
  EXPECT_DOUBLE_EQ(min_jerk(-0.3), 0.0);
  EXPECT_DOUBLE_EQ(min_jerk(1.7), 1.0);
  // Zero velocity at the ends: a small step moves it by O(h^3).
  const double h = 1e-3;
  EXPECT_LT(min_jerk(h), 20 * h * h * h);
  EXPECT_LT(1.0 - min_jerk(1.0 - h), 20 * h * h * h);
  for (double s = 0; s < 1; s += 0.05) EXPECT_LE(min_jerk(s), min_jerk(s + 0.05));
}

}  // namespace
}  // namespace egowam::geo
