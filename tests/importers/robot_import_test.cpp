#include "egowam/importers/robot_import.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <random>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/geometry/rotation.h"
#include "egowam/io/episode_store.h"
#include "egowam/sim/kinematics.h"
#include "egowam/sim/scene.h"
#include "importers/synthetic_aria.h"

namespace egowam::importers {

using namespace io;          // the episode store and datasets the imports write
namespace {
namespace stdfs = std::filesystem;

// The ARX5 chain as URDF (../shared/reference/arx5_kinematics.md), two arms on a base.
std::string arm_urdf(const std::string& side, double y) {
  std::ostringstream u;
  const std::string p = side + "_";
  auto link = [&](const std::string& name) {
    u << "<link name='" << p << name << "'><inertial><origin xyz='0 0 0'/><mass value='0.2'/>"
      << "<inertia ixx='1e-3' iyy='1e-3' izz='1e-3' ixy='0' ixz='0' iyz='0'/></inertial></link>\n";
  };
  auto joint = [&](const std::string& name, const std::string& parent, const std::string& child,
                   const std::string& xyz, const std::string& rpy, const std::string& axis, const std::string& type) {
    u << "<joint name='" << name << "' type='" << type << "'><parent link='" << parent << "'/><child link='"
      << child << "'/><origin xyz='" << xyz << "' rpy='" << rpy << "'/>";
    if (type != "fixed") u << "<axis xyz='" << axis << "'/><limit lower='-3.2' upper='3.2' effort='10' velocity='3'/>";
    u << "</joint>\n";
  };
  for (const char* l : {"base", "link1", "link2", "link3", "link4", "link5", "link6"}) link(l);
  joint(p + "mount", "world_base", p + "base", "0 " + std::to_string(y) + " " + std::to_string(sim::kArmBaseZ), "0 0 0", "", "fixed");
  joint(p + "j1", p + "base", p + "link1", "0 0 0.0603", "0 0 0", "0 0 1", "revolute");
  joint(p + "j2", p + "link1", p + "link2", "0.02 0 0.0402", "0 0 0", "0 1 0", "revolute");
  joint(p + "j3", p + "link2", p + "link3", "-0.264 0 0", "-3.1416 0 0", "0 1 0", "revolute");
  joint(p + "j4", p + "link3", p + "link4", "0.245 0 -0.056", "0 0 0", "0 1 0", "revolute");
  joint(p + "j5", p + "link4", p + "link5", "0.06575 -0.001 -0.0825", "0 0 0", "0 0 1", "revolute");
  joint(p + "j6", p + "link5", p + "link6", "0.02845 0 0.0825", "-3.1416 0 0", "1 0 0", "revolute");
  return u.str();
}

struct RobotLog {
  std::string dir;
  std::vector<sim::Vector6d> q_left, q_right;
  std::vector<double> g_left, g_right;
  geo::SE3 T_world_cam;
  int rows = 12;

  void write(const std::string& d, bool urdf) {
    dir = d;
    stdfs::create_directories(dir + "/images");
    // Model: the simulator's robot scene (MJCF) or the URDF of the same chain.
    if (urdf) {
      std::ofstream(dir + "/robot.urdf") << "<robot name='arx5_pair'>\n<link name='world_base'/>\n"
                                         << arm_urdf("left", sim::kArmBaseY) << arm_urdf("right", -sim::kArmBaseY)
                                         << "</robot>\n";
    } else {
      std::mt19937_64 rng(3);
      std::ofstream(dir + "/robot.xml") << sim::build_mjcf(sim::sample_scene("robot", "lab", false, rng));
    }
    // Camera: above and behind the arms, looking down at the table.
    T_world_cam = geo::SE3(geo::rotation_from_ypr(Eigen::Vector3d(-M_PI / 2, 0, -M_PI / 2 - 0.9)),
                           Eigen::Vector3d(-0.05, 0.0, 1.25));
    {
      std::ofstream cam(dir + "/cameras.json");
      cam << std::setprecision(17) << "{\"ego\": {\"T_world_cam\": [";
      const Eigen::Matrix4d T = T_world_cam.matrix();
      for (int r = 0; r < 4; ++r)
        cam << (r ? ", " : "") << "[" << T(r, 0) << ", " << T(r, 1) << ", " << T(r, 2) << ", " << T(r, 3) << "]";
      cam << "], \"K\": [[20, 0, 7.5], [0, 20, 5.5], [0, 0, 1]]}, \"wrist_left\": {\"K\": [[10, 0, 7.5], [0, 10, "
             "5.5], [0, 0, 1]]}}\n";
    }
    // Joint angles within the limits; frames as PNG images.
    std::mt19937_64 rng(11);
    const sim::ArmLimits lim;
    std::ofstream log(dir + "/log.csv");
    log << std::setprecision(17) << "t_ns";
    for (const char* side : {"left", "right"})
      for (int j = 1; j <= 6; ++j) log << "," << side << "_j" << j;
    log << ",gripper_left,gripper_right,ego_image,wrist_left_image,note\n";
    for (int i = 0; i < rows; ++i) {
      sim::Vector6d ql, qr;
      for (int j = 0; j < 6; ++j) {
        std::uniform_real_distribution<double> u(lim.lower[j] + 0.05, lim.upper[j] - 0.05);
        ql[j] = u(rng);
        qr[j] = u(rng);
      }
      q_left.push_back(ql);
      q_right.push_back(qr);
      g_left.push_back(i / double(rows));
      g_right.push_back(1.0 - i / double(rows));
      cv::Mat img(12, 16, CV_8UC3, cv::Scalar(i, 2 * i, 3 * i));
      cv::imwrite(dir + "/images/ego_" + std::to_string(i) + ".png", img);
      cv::imwrite(dir + "/images/wl_" + std::to_string(i) + ".png", img);
      log << 1'000'000'000 + i * 33'333'333LL;
      for (int j = 0; j < 6; ++j) log << "," << ql[j];
      for (int j = 0; j < 6; ++j) log << "," << qr[j];
      log << "," << g_left.back() << "," << g_right.back() << ",images/ego_" << i << ".png,images/wl_" << i
          << ".png,x\n";
    }
  }
};

std::string temp_dir(const std::string& tag) {
  const std::string d = (stdfs::temp_directory_path() / ("egowam_robot_" + tag + "_" + std::to_string(getpid()))).string();
  stdfs::remove_all(d);
  stdfs::create_directories(d);
  return d;
}

RobotImportOptions options_for(const RobotLog& log, bool urdf) {
  RobotImportOptions o;
  o.logs = {log.dir + "/log.csv"};
  o.model = log.dir + (urdf ? "/robot.urdf" : "/robot.xml");
  o.cameras = log.dir + "/cameras.json";
  o.out = log.dir + "/dataset";
  o.task = "stack";
  o.compression = 1;
  if (urdf) {
    // MuJoCo fuses URDF fixed links, so the EE is link6 plus the published 0.145 m offset.
    o.left.ee = "left_link6";
    o.right.ee = "right_link6";
    o.left.ee_offset = o.right.ee_offset = Eigen::Vector3d(0.145, 0, 0);
  }
  return o;
}

// FK of the log reproduces the simulator arm's known EE poses (sim::Arx5Kinematics, from the
// published joint table), re-expressed in the ego camera.
void expect_known_ee_poses(bool urdf) {
  RobotLog log;
  log.write(temp_dir(urdf ? "urdf" : "mjcf"), urdf);
  const RobotImportSummary s = import_robot(options_for(log, urdf));
  ASSERT_EQ(s.episodes.size(), 1u);
  const Episode ep = read_episode(s.episodes[0]);
  ASSERT_EQ(ep.length(), log.rows);
  EXPECT_EQ(ep.meta.embodiment, "robot");
  EXPECT_NEAR(ep.meta.fps, 30.0, 0.01);
  ASSERT_EQ(ep.num_joints, 12);
  Eigen::Matrix4d T_base_l = Eigen::Matrix4d::Identity(), T_base_r = Eigen::Matrix4d::Identity();
  T_base_l.topRightCorner<3, 1>() = Eigen::Vector3d(0, sim::kArmBaseY, sim::kArmBaseZ);
  T_base_r.topRightCorner<3, 1>() = Eigen::Vector3d(0, -sim::kArmBaseY, sim::kArmBaseZ);
  const sim::Arx5Kinematics left(T_base_l), right(T_base_r);
  const geo::SE3 T_cam_world = log.T_world_cam.inverse();
  for (int i = 0; i < log.rows; ++i) {
    const geo::SE3 truth_l = T_cam_world * geo::SE3::from_matrix_unchecked(left.fk(log.q_left[i]));
    const geo::SE3 truth_r = T_cam_world * geo::SE3::from_matrix_unchecked(right.fk(log.q_right[i]));
    const geo::SE3 got_l = geo::SE3::from_matrix_unchecked(ep.T_world_ee_left[i]);
    const geo::SE3 got_r = geo::SE3::from_matrix_unchecked(ep.T_world_ee_right[i]);
    EXPECT_LT(testing::position_error_m(got_l, truth_l), 1e-4) << "row " << i;
    EXPECT_LT(testing::rotation_error_deg(got_l, truth_l), 0.05) << "row " << i;
    EXPECT_LT(testing::position_error_m(got_r, truth_r), 1e-4) << "row " << i;
    EXPECT_LT(testing::rotation_error_deg(got_r, truth_r), 0.05) << "row " << i;
    EXPECT_TRUE(ep.cameras.at("ego").T_world_cam[i].isIdentity(1e-12));
    EXPECT_FLOAT_EQ(ep.gripper[2 * i], static_cast<float>(log.g_left[i]));
    EXPECT_FLOAT_EQ(ep.gripper[2 * i + 1], static_cast<float>(log.g_right[i]));
    EXPECT_DOUBLE_EQ(ep.joints_q[12 * i + 7], log.q_right[i][1]);
  }
  EXPECT_TRUE(ep.cameras.count("wrist_left"));
  EXPECT_DOUBLE_EQ(ep.cameras.at("ego").K(0, 0), 20.0);
  stdfs::remove_all(log.dir);
}

TEST(RobotImport, MjcfForwardKinematicsReproducesKnownEePoses) { expect_known_ee_poses(false); }
TEST(RobotImport, UrdfForwardKinematicsReproducesKnownEePoses) { expect_known_ee_poses(true); }

TEST(RobotImport, ModelFrameKeepsExtrinsics) {
  RobotLog log;
  log.write(temp_dir("modelframe"), false);
  RobotImportOptions o = options_for(log, false);
  o.frame = "model";
  o.width = 8;
  o.height = 6;
  const Episode ep = read_episode(import_robot(o).episodes.at(0));
  Eigen::Matrix4d T_base_l = Eigen::Matrix4d::Identity();
  T_base_l.topRightCorner<3, 1>() = Eigen::Vector3d(0, sim::kArmBaseY, sim::kArmBaseZ);
  const sim::Arx5Kinematics left(T_base_l);
  EXPECT_LT((ep.T_world_ee_left[3] - left.fk(log.q_left[3])).norm(), 1e-6);
  EXPECT_LT((ep.cameras.at("ego").T_world_cam[0] - log.T_world_cam.matrix()).norm(), 1e-9);
  EXPECT_EQ(ep.cameras.at("ego").width, 8);
  EXPECT_NEAR(ep.cameras.at("ego").K(0, 0), 10.0, 1e-12);  // 20 px * 8/16
  stdfs::remove_all(log.dir);
}

TEST(RobotImport, FromConfigReadsArms) {
  Config c = Config::load("import/default");
  c.apply_overrides({"import.robot.left.ee=left_link6", "import.robot.left.ee_offset=[0.145, 0, 0]",
                     "import.robot.frame=model"});
  const RobotImportOptions o = RobotImportOptions::from_config(c);
  EXPECT_EQ(o.left.ee, "left_link6");
  EXPECT_DOUBLE_EQ(o.left.ee_offset.x(), 0.145);
  EXPECT_EQ(o.right.ee, "right_ee");
  ASSERT_EQ(o.right.joints.size(), 6u);
  EXPECT_EQ(o.right.joints[5], "right_j6");
  EXPECT_EQ(o.frame, "model");
}

class RobotMalformed : public ::testing::Test {
 protected:
  void SetUp() override {
    log_.write(temp_dir(::testing::UnitTest::GetInstance()->current_test_info()->name()), false);
  }
  void TearDown() override { stdfs::remove_all(log_.dir); }
  std::string csv() const { return log_.dir + "/log.csv"; }
  std::string expect_failure() {
    try {
      import_robot(options_for(log_, false));
    } catch (const Error& e) {
      EXPECT_FALSE(stdfs::exists(log_.dir + "/dataset")) << "partial output left behind";
      return e.what();
    }
    ADD_FAILURE() << "import succeeded on malformed input";
    return "";
  }
  void edit_field(int line, const std::string& column, const std::string& value) {
    auto lines = testing::read_lines(csv());
    auto split = [](const std::string& s) {
      std::vector<std::string> f;
      std::stringstream ss(s);
      std::string x;
      while (std::getline(ss, x, ',')) f.push_back(x);
      return f;
    };
    const auto header = split(lines[0]);
    auto f = split(lines[line - 1]);
    for (size_t i = 0; i < header.size(); ++i)
      if (header[i] == column) f[i] = value;
    std::string joined;
    for (size_t i = 0; i < f.size(); ++i) joined += (i ? "," : "") + f[i];
    lines[line - 1] = joined;
    testing::write_lines(csv(), lines);
  }
  RobotLog log_;
};

TEST_F(RobotMalformed, MissingJointColumn) {
  auto lines = testing::read_lines(csv());
  lines[0].replace(lines[0].find("right_j4"), 8, "right_jx");
  testing::write_lines(csv(), lines);
  EXPECT_NE(expect_failure().find("log.csv: line 1 (header): missing column 'right_j4'"), std::string::npos);
}

TEST_F(RobotMalformed, NonMonotonicTimestamps) {
  edit_field(5, "t_ns", "1000000000");
  const std::string msg = expect_failure();
  EXPECT_NE(msg.find("log.csv: line 5, column 't_ns'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("must increase"), std::string::npos) << msg;
}

TEST_F(RobotMalformed, UnreadableImage) {
  std::ofstream(log_.dir + "/images/ego_6.png", std::ios::trunc) << "garbage";
  const std::string msg = expect_failure();
  EXPECT_NE(msg.find("log.csv: line 8, column 'ego_image'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unreadable image"), std::string::npos) << msg;
}

TEST_F(RobotMalformed, FrameWithoutImage) {
  edit_field(3, "ego_image", "");
  EXPECT_NE(expect_failure().find("log.csv: line 3, column 'ego_image': empty image path"), std::string::npos);
}

TEST_F(RobotMalformed, GripperOutOfRange) {
  edit_field(4, "gripper_right", "1.7");
  EXPECT_NE(expect_failure().find("log.csv: line 4, column 'gripper_right': gripper 1.7 outside [0, 1]"),
            std::string::npos);
}

TEST_F(RobotMalformed, NonRigidExtrinsics) {
  auto lines = testing::read_lines(log_.dir + "/cameras.json");
  lines[0].replace(lines[0].find("[0, 0, 0, 1]"), 12, "[0, 0, 0.5, 1]");  // not a rigid transform
  testing::write_lines(log_.dir + "/cameras.json", lines);
  const std::string msg = expect_failure();
  EXPECT_NE(msg.find("cameras.json: key 'ego.T_world_cam'"), std::string::npos) << msg;
}

}  // namespace
}  // namespace egowam::importers
