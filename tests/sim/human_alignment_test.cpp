// Grasp-frame and gripper agreement between the human and the robot over 20 seeds per human
// style (slow: about a second per episode pair without images).
#include <gtest/gtest.h>

#include "sim/grasp_probe.h"

namespace egowam::sim {
namespace {

TEST(HumanAlignment, GraspFrameMatchesTheRobotOver20Seeds) { testing::expect_grasps_match_the_robot(20, true); }

}  // namespace
}  // namespace egowam::sim
