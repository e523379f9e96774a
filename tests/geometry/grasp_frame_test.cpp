#include "egowam/geometry/grasp_frame.h"

#include <gtest/gtest.h>

namespace egowam::geo {
namespace {

void expect_rotation(const Eigen::Matrix3d& R) {
  EXPECT_TRUE((R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-12));
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
}

TEST(GraspFrame, AxesFromApproachAndClosingAxis) {
  // Approach along world +x, jaws closing along world y: the identity rotation.
  const auto T = grasp_frame(Eigen::Vector3d(0.3, -0.1, 0.8), Eigen::Vector3d(2, 0, 0), Eigen::Vector3d(0, 0.5, 0));
  ASSERT_TRUE(T);
  EXPECT_TRUE(T->R.isApprox(Eigen::Matrix3d::Identity(), 1e-12));
  EXPECT_TRUE(T->t.isApprox(Eigen::Vector3d(0.3, -0.1, 0.8)));
  // z = x × y: approach +y, closing +z gives z = +x (right-handed).
  const auto U = grasp_frame(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(U);
  EXPECT_TRUE(U->R.col(2).isApprox(Eigen::Vector3d::UnitX(), 1e-12));
}

TEST(GraspFrame, KeepsApproachExactAndOrthogonalisesTheClosingAxis) {
  const Eigen::Vector3d approach = Eigen::Vector3d(0.3, -0.8, 0.5);
  const Eigen::Vector3d closing = Eigen::Vector3d(0.9, 0.4, -0.1);  // not orthogonal to approach
  const auto T = grasp_frame(Eigen::Vector3d(1, 2, 3), approach, closing);
  ASSERT_TRUE(T);
  expect_rotation(T->R);
  EXPECT_TRUE(T->R.col(0).isApprox(approach.normalized(), 1e-12));
  // y lies in the plane of approach and closing axis, on the closing axis' side.
  EXPECT_NEAR(T->R.col(1).dot(approach.cross(closing)), 0.0, 1e-12);
  EXPECT_GT(T->R.col(1).dot(closing), 0.0);
}

TEST(GraspFrame, DegenerateInputsGiveNothing) {
  EXPECT_FALSE(grasp_frame(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY()));
  EXPECT_FALSE(grasp_frame(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), Eigen::Vector3d(-3, 0, 0)));
  EXPECT_FALSE(grasp_frame(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), Eigen::Vector3d::Zero()));
}

// A right hand holding a cup from behind: palm facing +x (world), fingers pointing +y.
HandLandmarks cup_grasp_hand(double closure) {
  HandLandmarks h;
  h.palm = Eigen::Vector3d(0.3, -0.2, 0.8);
  h.wrist = h.palm - Eigen::Vector3d(0, 0.08, 0);
  h.palm_normal = Eigen::Vector3d(2, 0, 0);
  // Opening the hand moves the tips apart along y and back into the palm plane.
  const double spread = 0.03 + 0.05 * (1 - closure), depth = 0.04 * closure;
  h.thumb_tip = h.palm + Eigen::Vector3d(depth, -spread, 0.0);
  h.index_tip = h.palm + Eigen::Vector3d(depth, spread, 0.015);
  h.middle_tip = h.palm + Eigen::Vector3d(depth, spread, -0.015);
  return h;
}

TEST(GraspFrame, HandFrameIsTheRobotsFrontGraspAndDoesNotMoveWhileClosing) {
  for (double closure : {0.0, 0.5, 1.0}) {
    const auto T = grasp_frame_from_hand(cup_grasp_hand(closure), /*left=*/false);
    ASSERT_TRUE(T) << closure;
    expect_rotation(T->R);
    // Approach = palm normal, closing axis = thumb -> fingertips: the robot's front grasp.
    EXPECT_TRUE(T->R.isApprox(Eigen::Matrix3d::Identity(), 1e-12)) << closure;
    EXPECT_TRUE(T->t.isApprox(Eigen::Vector3d(0.3 + kHandGraspDepth_m, -0.2, 0.8), 1e-12)) << closure;
  }
}

TEST(GraspFrame, LeftHandIsTheMirrorImage) {
  // A left hand holding the cup from behind: fingers wrap its right side (-y), thumb its left.
  HandLandmarks h = cup_grasp_hand(0.8);
  for (Eigen::Vector3d* p : {&h.wrist, &h.thumb_tip, &h.index_tip, &h.middle_tip}) p->y() = 2 * h.palm.y() - p->y();
  const auto T = grasp_frame_from_hand(h, /*left=*/true);
  ASSERT_TRUE(T);
  // The same frame as the right hand's (and the robot's): x forward, y left, z up.
  EXPECT_TRUE(T->R.isApprox(Eigen::Matrix3d::Identity(), 1e-12));
  // Read as a right hand, it would be rolled upside down.
  EXPECT_TRUE(grasp_frame_from_hand(h, /*left=*/false)->R.col(2).isApprox(-Eigen::Vector3d::UnitZ(), 1e-12));
}

TEST(GraspFrame, HandClosingAxisFallsBackToTheFingersDirection) {
  HandLandmarks h = cup_grasp_hand(1.0);
  h.index_tip = h.middle_tip = h.thumb_tip;  // a fist: the tips meet
  const auto T = grasp_frame_from_hand(h, /*left=*/false, 0.05);
  ASSERT_TRUE(T);
  EXPECT_TRUE(T->R.col(1).isApprox(Eigen::Vector3d::UnitY(), 1e-12));  // wrist -> palm
  EXPECT_TRUE(T->t.isApprox(h.palm + Eigen::Vector3d(0.05, 0, 0), 1e-12));
  h.palm_normal.setZero();
  EXPECT_FALSE(grasp_frame_from_hand(h, false));
}

TEST(GraspFrame, ClosureFromTipDistance) {
  EXPECT_DOUBLE_EQ(closure_from_tip_distance(0.08, 0.08, 0.02), 0.0);
  EXPECT_DOUBLE_EQ(closure_from_tip_distance(0.02, 0.08, 0.02), 1.0);
  EXPECT_NEAR(closure_from_tip_distance(0.05, 0.08, 0.02), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(closure_from_tip_distance(0.2, 0.08, 0.02), 0.0);
  EXPECT_DOUBLE_EQ(closure_from_tip_distance(0.0, 0.08, 0.02), 1.0);
  EXPECT_DOUBLE_EQ(closure_from_tip_distance(0.05, 0.02, 0.08), 0.0);  // no span
}

}  // namespace
}  // namespace egowam::geo
