#include "egowam/importers/aria_import.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "egowam/core/error.h"
#include "egowam/io/dataset.h"
#include "egowam/io/episode_store.h"
#include "importers/synthetic_aria.h"

namespace egowam::importers {

using namespace io;          // the episode store and datasets the imports write
using namespace io::import;  // the formats they read
namespace {
namespace stdfs = std::filesystem;
using testing::SyntheticAria;

std::string temp_dir(const std::string& tag) {
  const std::string d = (stdfs::temp_directory_path() / ("egowam_aria_" + tag + "_" + std::to_string(getpid()))).string();
  stdfs::remove_all(d);
  stdfs::create_directories(d);
  return d;
}

AriaImportOptions options_for(const std::string& dir, const std::string& out = "dataset") {
  AriaImportOptions o;
  o.mps_dir = dir + "/mps";
  o.frames = dir + "/frames";
  o.out = dir + "/" + out;
  o.task = "pour";
  o.scene = "kitchen";
  o.width = 32;
  o.height = 24;
  o.episode_length_s = 10;
  o.min_episode_s = 0.3;
  o.compression = 1;
  return o;
}

std::vector<Episode> read_all(const AriaImportSummary& s) {
  std::vector<Episode> out;
  for (const auto& p : s.episodes) out.push_back(read_episode(p));
  return out;
}

geo::SE3 pose(const Pose& T) { return geo::SE3::from_matrix_unchecked(T); }

// One clean recording imported once, shared by the tests that only read its output.
class AriaImport : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(temp_dir("clean"));
    rec_ = new SyntheticAria();
    rec_->write(*dir_);
    summary_ = new AriaImportSummary(import_aria(options_for(*dir_)));
  }
  static void TearDownTestSuite() {
    stdfs::remove_all(*dir_);
    delete dir_;
    delete rec_;
    delete summary_;
  }
  static std::string* dir_;
  static SyntheticAria* rec_;
  static AriaImportSummary* summary_;
};
std::string* AriaImport::dir_ = nullptr;
SyntheticAria* AriaImport::rec_ = nullptr;
AriaImportSummary* AriaImport::summary_ = nullptr;

TEST_F(AriaImport, ReproducesKnownCameraPoses) {
  ASSERT_EQ(summary_->episodes.size(), 1u);
  const Episode ep = read_episode(summary_->episodes[0]);
  const auto times = rec_->frame_times_ns();
  ASSERT_EQ(ep.length(), static_cast<int64_t>(times.size()));
  EXPECT_EQ(ep.meta.embodiment, "human");
  EXPECT_EQ(ep.meta.source, "aria");
  EXPECT_EQ(ep.meta.task, "pour");
  EXPECT_NEAR(ep.meta.fps, 30.0, 0.01);
  const auto& cam = ep.cameras.at("ego");
  EXPECT_EQ(cam.width, 32);
  EXPECT_EQ(cam.height, 24);
  double worst_m = 0, worst_deg = 0;
  for (int64_t f = 0; f < ep.length(); ++f) {
    ASSERT_EQ(ep.t_ns[f], times[f]);
    const double s = rec_->seconds(ep.t_ns[f]);
    const geo::SE3 truth = rec_->T_world_device(s) * rec_->T_device_camera();
    worst_m = std::max(worst_m, testing::position_error_m(pose(cam.T_world_cam[f]), truth));
    worst_deg = std::max(worst_deg, testing::rotation_error_deg(pose(cam.T_world_cam[f]), truth));
  }
  EXPECT_LT(worst_m, 1e-3);
  EXPECT_LT(worst_deg, 0.1);
}

TEST_F(AriaImport, AppliesDeviceToCameraOnTheRight) {
  // T_world_cam = T_world_device * T_device_camera; the inverted orders are decimetres off.
  const Episode ep = read_episode(summary_->episodes[0], {.images = false});
  const auto& cam = ep.cameras.at("ego");
  for (int64_t f = 0; f < ep.length(); f += 10) {
    const double s = rec_->seconds(ep.t_ns[f]);
    const geo::SE3 T_wd = rec_->T_world_device(s), T_dc = rec_->T_device_camera();
    const geo::SE3 imported = pose(cam.T_world_cam[f]);
    EXPECT_LT(testing::position_error_m(imported, T_wd * T_dc), 1e-3);
    EXPECT_GT(testing::position_error_m(imported, T_dc * T_wd), 0.05);
    EXPECT_GT(testing::position_error_m(imported, T_wd * T_dc.inverse()), 0.05);
    EXPECT_GT(testing::rotation_error_deg(imported, T_wd), 10.0);
  }
}

TEST_F(AriaImport, ReproducesKnownHandPosesAndGrip) {
  const Episode ep = read_episode(summary_->episodes[0], {.images = false});
  double worst_m = 0, worst_deg = 0, worst_grip = 0;
  for (int64_t f = 0; f < ep.length(); ++f) {
    const double s = rec_->seconds(ep.t_ns[f]);
    for (int k = 0; k < 2; ++k) {
      const std::string side = k == 0 ? "left" : "right";
      const geo::SE3 imported = pose(k == 0 ? ep.T_world_ee_left[f] : ep.T_world_ee_right[f]);
      const geo::SE3 truth = rec_->T_world_grasp(side, s);
      worst_m = std::max(worst_m, testing::position_error_m(imported, truth));
      worst_deg = std::max(worst_deg, testing::rotation_error_deg(imported, truth));
      const double d = rec_->tip_distance(side, s);
      const double grip = std::clamp((0.08 - d) / 0.06, 0.0, 1.0);
      worst_grip = std::max(worst_grip, std::abs(grip - ep.gripper[2 * f + k]));
    }
  }
  EXPECT_LT(worst_m, 1e-3);
  EXPECT_LT(worst_deg, 0.1);
  EXPECT_LT(worst_grip, 0.01);
  EXPECT_TRUE(summary_->grip_from_landmarks);
  // Every written frame has both hands tracked (a masked hand ends the episode).
  ASSERT_EQ(ep.tracked.size(), static_cast<size_t>(2 * ep.length()));
  for (uint8_t v : ep.tracked) EXPECT_EQ(v, 1);
}

TEST_F(AriaImport, GraspFrameIsNotThePalmFrame) {
  // The grasp frame's origin is 4.2 cm out of the palm and its x the palm normal: the old
  // palm_normal frame (x = wrist - palm, origin at the palm) is centimetres and 90 degrees off.
  const Episode ep = read_episode(summary_->episodes[0], {.images = false});
  const geo::SE3 imported = pose(ep.T_world_ee_right[0]);
  const geo::SE3 palm = rec_->T_world_hand("right", rec_->seconds(ep.t_ns[0]));
  EXPECT_NEAR(testing::position_error_m(imported, palm), 0.042, 1e-3);
  EXPECT_GT(testing::rotation_error_deg(imported, palm), 60.0);
}

TEST_F(AriaImport, CountsStaleHandSamples) {
  // Rows at 60 Hz, new values at 20 Hz: two of every three rows repeat the previous one.
  const HandCounts& c = summary_->left;
  EXPECT_EQ(c.samples, 240);
  EXPECT_EQ(c.stale, 160);
  EXPECT_EQ(c.missing, 0);
  EXPECT_EQ(c.frames_masked, 0);
  EXPECT_GT(c.frames_interpolated, 0);
  EXPECT_EQ(summary_->frames_written, summary_->frames);
  EXPECT_NE(summary_->to_string().find("160 stale"), std::string::npos);
}

TEST_F(AriaImport, WritesPinholeImagesAndIntrinsics) {
  const Episode ep = read_episode(summary_->episodes[0]);
  const auto& cam = ep.cameras.at("ego");
  // Default focal: the fisheye f scaled to the output width; centred principal point.
  EXPECT_NEAR(cam.K(0, 0), 0.6 * 64 * 32 / 64.0, 1e-9);
  EXPECT_NEAR(cam.K(0, 2), 15.5, 1e-9);
  EXPECT_NEAR(cam.K(1, 2), 11.5, 1e-9);
  ASSERT_EQ(cam.rgb.size(), static_cast<size_t>(ep.length()) * 24 * 32 * 3);
  // The synthetic frames (BGR on disk) carry a frame-dependent red channel k * 7, stored
  // as RGB channel 0; undistortion and resizing keep a constant channel constant.
  const size_t centre = (12 * 32 + 16) * 3;
  EXPECT_EQ(cam.rgb[centre + 0], 0);
  EXPECT_EQ(cam.rgb[24 * 32 * 3 * 3 + centre + 0], 21);
}

TEST(AriaImportOptions, SplitsLongRecordingsIntoEpisodes) {
  const std::string dir = temp_dir("split");
  SyntheticAria rec;
  rec.write(dir);
  AriaImportOptions o = options_for(dir);
  o.episode_length_s = 1.0;
  const AriaImportSummary s = import_aria(o);
  ASSERT_EQ(s.episodes.size(), 4u);  // 114 frames: 30 + 30 + 30 + 24
  int64_t total = 0;
  int64_t last_t = 0;
  for (const auto& ep : read_all(s)) {
    EXPECT_LE(ep.length(), 30);
    EXPECT_GT(ep.t_ns.front(), last_t);
    last_t = ep.t_ns.back();
    total += ep.length();
  }
  EXPECT_EQ(total, s.frames);
  // A dataset folder the loader opens: manifest.json lists the four human episodes.
  const io::Dataset dataset = io::Dataset::open(dir + "/dataset");
  ASSERT_EQ(dataset.size(), 4);
  EXPECT_EQ(dataset.count_of("human"), 4);
  EXPECT_EQ(dataset.total_frames(), s.frames);
  // A second import into the same folder is refused before anything is written.
  try {
    import_aria(o);
    ADD_FAILURE() << "import into a non-empty dataset folder";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("exists and is not empty"), std::string::npos) << e.what();
  }
  EXPECT_EQ(io::Dataset::open(dir + "/dataset").size(), 4);
  stdfs::remove_all(dir);
}

TEST(AriaImportOptions, InterpolatesShortGapsAndMasksLongOnes) {
  const std::string dir = temp_dir("gaps");
  SyntheticAria rec;
  rec.left_gaps = {{1.0, 1.12}};   // shorter than max_hand_gap_s
  rec.right_gaps = {{2.0, 2.6}};   // longer
  rec.write(dir);

  AriaImportOptions o = options_for(dir);
  const AriaImportSummary s = import_aria(o);
  EXPECT_GT(s.left.missing, 0);
  EXPECT_GT(s.left.frames_gap_filled, 0);
  EXPECT_EQ(s.left.frames_masked, 0);
  EXPECT_GT(s.right.frames_masked, 15);
  EXPECT_EQ(s.frames_hand_masked, s.right.frames_masked);
  ASSERT_EQ(s.episodes.size(), 2u);  // split at the long gap, no masked frame written
  bool saw_gap_filled = false;
  for (const auto& ep : read_all(s)) {
    for (int64_t f = 0; f < ep.length(); ++f) {
      const double t = rec.seconds(ep.t_ns[f]);
      EXPECT_FALSE(t >= 2.0 && t < 2.6) << "masked frame written at " << t << " s";
      if (t >= 1.0 && t < 1.12) saw_gap_filled = true;
      // Gap-filled frames still match the known poses (the palm's motion is linear; the grasp
      // origin, 4.2 cm out of it, turns with it: well under a millimetre across the gap).
      const geo::SE3 truth = rec.T_world_grasp("left", t);
      EXPECT_LT(testing::position_error_m(pose(ep.T_world_ee_left[f]), truth), 1e-3);
      EXPECT_LT(testing::rotation_error_deg(pose(ep.T_world_ee_left[f]), truth), 0.1);
    }
  }
  EXPECT_TRUE(saw_gap_filled);

  // A larger max gap interpolates across the long gap too: one episode.
  o.out = dir + "/wide";
  o.hands.max_gap_s = 1.0;
  const AriaImportSummary wide = import_aria(o);
  EXPECT_EQ(wide.episodes.size(), 1u);
  EXPECT_EQ(wide.right.frames_masked, 0);
  EXPECT_GT(wide.right.frames_gap_filled, 15);

  // A small one masks the short gap as well.
  o.out = dir + "/narrow";
  o.hands.max_gap_s = 0.06;
  const AriaImportSummary narrow = import_aria(o);
  EXPECT_GT(narrow.left.frames_masked, 0);
  EXPECT_EQ(narrow.episodes.size(), 3u);
  stdfs::remove_all(dir);
}

TEST(AriaImportOptions, WristAndPalmFileWithoutLandmarks) {
  const std::string dir = temp_dir("wristpalm");
  SyntheticAria rec;
  rec.landmarks = false;
  rec.write(dir);
  // The grasp frame needs fingertips: the default refuses the file, naming it.
  try {
    import_aria(options_for(dir, "refused"));
    ADD_FAILURE() << "import without landmarks did not fail";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("wrist_and_palm_poses.csv"), std::string::npos) << msg;
    EXPECT_NE(msg.find("hand_frame=palm_normal"), std::string::npos) << msg;
  }
  // The old palm frame imports it.
  AriaImportOptions o = options_for(dir);
  o.hands.frame = "palm_normal";
  const AriaImportSummary s = import_aria(o);
  EXPECT_FALSE(s.grip_from_landmarks);
  EXPECT_NE(s.hand_file.find("wrist_and_palm_poses.csv"), std::string::npos);
  const Episode ep = read_episode(s.episodes.at(0), {.images = false});
  for (int64_t f = 0; f < ep.length(); ++f) {
    const double t = rec.seconds(ep.t_ns[f]);
    EXPECT_LT(testing::position_error_m(pose(ep.T_world_ee_right[f]), rec.T_world_hand("right", t)), 1e-3);
    EXPECT_LT(testing::rotation_error_deg(pose(ep.T_world_ee_right[f]), rec.T_world_hand("right", t)), 0.1);
    EXPECT_EQ(ep.gripper[2 * f], 0.f);
  }
  stdfs::remove_all(dir);
}

TEST(AriaImportOptions, DeviceWristHandFrame) {
  const std::string dir = temp_dir("devwrist");
  SyntheticAria rec;
  rec.write(dir);
  AriaImportOptions o = options_for(dir);
  o.hands.frame = "device_wrist";
  const Episode ep = read_episode(import_aria(o).episodes.at(0), {.images = false});
  for (int64_t f = 0; f < ep.length(); ++f) {
    const double t = rec.seconds(ep.t_ns[f]);
    const geo::SE3 palm = rec.T_world_hand("left", t);
    const geo::SE3 wrist(palm.R, palm.t + 0.08 * palm.R.col(0));
    EXPECT_LT(testing::position_error_m(pose(ep.T_world_ee_left[f]), wrist), 1e-3);
    EXPECT_LT(testing::rotation_error_deg(pose(ep.T_world_ee_left[f]), wrist), 0.1);
  }
  stdfs::remove_all(dir);
}

TEST(AriaImportOptions, FromConfigReadsTheImportSection) {
  Config c = Config::load("import/default");
  c.apply_overrides({"import.aria.width=96", "import.aria.max_hand_gap_s=0.4", "import.aria.hand_frame=device_wrist"});
  const AriaImportOptions o = AriaImportOptions::from_config(c);
  EXPECT_EQ(o.width, 96);
  EXPECT_EQ(o.height, 256);
  EXPECT_DOUBLE_EQ(o.hands.max_gap_s, 0.4);
  EXPECT_EQ(o.hands.frame, "device_wrist");
  EXPECT_DOUBLE_EQ(o.hands.grip_open_m, 0.08);
  // An empty config keeps the code's defaults, which the YAML file repeats.
  const AriaImportOptions d = AriaImportOptions::from_config(Config());
  EXPECT_EQ(d.width, 256);
  EXPECT_DOUBLE_EQ(d.hands.max_gap_s, 0.25);
  EXPECT_EQ(d.frames_without_pose, "error");
}

TEST(AriaImportOptions, FramesFromVideoAndTimestamps) {
  const std::string dir = temp_dir("video");
  SyntheticAria rec;
  rec.write(dir);
  // The same frames as an MJPG video plus a timestamps file (header line, one t_ns per line).
  const auto times = rec.frame_times_ns();
  {
    cv::VideoWriter video(dir + "/rec.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0,
                          cv::Size(rec.image_w, rec.image_h));
    ASSERT_TRUE(video.isOpened());
    std::ofstream ts(dir + "/rec.timestamps.txt");
    ts << "t_ns\n";
    for (int64_t t : times) {
      video.write(cv::imread(dir + "/frames/" + std::to_string(t) + ".png"));
      ts << t << "\n";
    }
  }
  AriaImportOptions o = options_for(dir);
  o.frames = dir + "/rec.avi";
  const AriaImportSummary s = import_aria(o);
  EXPECT_EQ(s.frames_written, static_cast<int64_t>(times.size()));
  const Episode ep = read_episode(s.episodes.at(0));
  EXPECT_EQ(ep.t_ns, times);
  const geo::SE3 truth = rec.T_world_device(rec.seconds(times[50])) * rec.T_device_camera();
  EXPECT_LT(testing::position_error_m(pose(ep.cameras.at("ego").T_world_cam[50]), truth), 1e-3);
  // Red channel k * 7 of frame 3 survives JPEG compression within a few levels.
  EXPECT_NEAR(ep.cameras.at("ego").rgb[24 * 32 * 3 * 3 + (12 * 32 + 16) * 3], 21, 4);

  // More timestamps than video frames is an error naming both files.
  {
    std::ofstream ts(dir + "/rec.timestamps.txt", std::ios::app);
    ts << times.back() + 33'333'333 << "\n";
  }
  o.out = dir + "/again";
  try {
    import_aria(o);
    ADD_FAILURE() << "accepted more timestamps than frames";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rec.avi"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(stdfs::exists(dir + "/again"));
  stdfs::remove_all(dir);
}

// Malformed inputs: each stops with a one-line message naming file, line and column, and
// leaves no output behind.
class AriaMalformed : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = temp_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    rec_.write(dir_);
  }
  void TearDown() override { stdfs::remove_all(dir_); }
  std::string traj() const { return dir_ + "/mps/slam/closed_loop_trajectory.csv"; }
  std::string hands() const { return dir_ + "/mps/hand_tracking/hand_tracking_results.csv"; }
  // Runs the import, expects failure, returns the message.
  std::string expect_failure() {
    try {
      import_aria(options_for(dir_));
    } catch (const Error& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
      EXPECT_FALSE(stdfs::exists(dir_ + "/dataset")) << "partial output left behind";
      for (const auto& entry : stdfs::directory_iterator(dir_))
        EXPECT_EQ(entry.path().filename().string().find("dataset"), std::string::npos) << entry.path();
      return msg;
    }
    ADD_FAILURE() << "import succeeded on malformed input";
    return "";
  }
  std::string dir_;
  SyntheticAria rec_;
};

TEST_F(AriaMalformed, MissingColumn) {
  auto lines = testing::read_lines(traj());
  lines[0].replace(lines[0].find("qw_world_device"), 15, "qw_world_dev");
  testing::write_lines(traj(), lines);
  const std::string msg = expect_failure();
  EXPECT_NE(msg.find("closed_loop_trajectory.csv: line 1 (header): missing column 'qw_world_device'"),
            std::string::npos)
      << msg;
}

TEST_F(AriaMalformed, MissingHandColumn) {
  auto lines = testing::read_lines(hands());
  lines[0].replace(lines[0].find("right_tracking_confidence"), 25, "right_confidence");
  testing::write_lines(hands(), lines);
  const std::string msg = expect_failure();
  EXPECT_NE(msg.find("hand_tracking_results.csv: line 1 (header): missing column 'right_tracking_confidence'"),
            std::string::npos)
      << msg;
}

TEST_F(AriaMalformed, NonMonotonicTimestamps) {
  auto lines = testing::read_lines(traj());
  std::swap(lines[100], lines[101]);  // file lines 101 and 102
  testing::write_lines(traj(), lines);
  const std::string msg = expect_failure();
  EXPECT_NE(msg.find("closed_loop_trajectory.csv: line 102, column 'tracking_timestamp_us'"), std::string::npos)
      << msg;
  EXPECT_NE(msg.find("must increase"), std::string::npos) << msg;
}

TEST_F(AriaMalformed, NonUnitQuaternion) {
  auto lines = testing::read_lines(traj());
  // Row at file line 51: replace qw (column 10) with 1.5.
  std::vector<std::string> f;
  std::stringstream ss(lines[50]);
  std::string field;
  while (std::getline(ss, field, ',')) f.push_back(field);
  f[9] = "1.5";
  std::string joined;
  for (size_t i = 0; i < f.size(); ++i) joined += (i ? "," : "") + f[i];
  lines[50] = joined;
  testing::write_lines(traj(), lines);
  const std::string msg = expect_failure();
  EXPECT_NE(msg.find("closed_loop_trajectory.csv: line 51, columns 'qx_world_device'..'qw_world_device'"),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("not unit"), std::string::npos) << msg;
}

TEST_F(AriaMalformed, NonUnitCalibrationQuaternion) {
  const std::string path = dir_ + "/mps/slam/online_calibration.jsonl";
  auto lines = testing::read_lines(path);
  const size_t w_begin = lines[1].rfind("\"UnitQuaternion\": [") + 19;
  lines[1].replace(w_begin, lines[1].find(',', w_begin) - w_begin, "2.0");  // w = 2: not unit
  testing::write_lines(path, lines);
  const std::string msg = expect_failure();
  EXPECT_NE(msg.find("online_calibration.jsonl: line 2, CameraCalibrations[1].T_Device_Camera.UnitQuaternion"),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("not unit"), std::string::npos) << msg;
}

TEST_F(AriaMalformed, FrameWithoutPose) {
  // A frame 0.5 s before the trajectory starts.
  const int64_t t = rec_.t0_us * 1000 - 500'000'000;
  stdfs::copy_file(dir_ + "/frames/" + std::to_string(rec_.frame_times_ns()[0]) + ".png",
                   dir_ + "/frames/" + std::to_string(t) + ".png");
  const std::string msg = expect_failure();
  EXPECT_NE(msg.find(std::to_string(t) + ".png: frame at " + std::to_string(t) + " ns has no device pose"),
            std::string::npos)
      << msg;
  // Dropping such frames is an explicit choice.
  AriaImportOptions o = options_for(dir_);
  o.frames_without_pose = "drop";
  EXPECT_EQ(import_aria(o).frames_without_pose, 1);
}

TEST_F(AriaMalformed, UnreadableImage) {
  const std::string bad = dir_ + "/frames/" + std::to_string(rec_.frame_times_ns()[40]) + ".png";
  std::ofstream(bad, std::ios::trunc) << "not a png";
  const std::string msg = expect_failure();
  EXPECT_NE(msg.find(bad + ": unreadable image"), std::string::npos) << msg;
}

TEST_F(AriaMalformed, BadNumber) {
  auto lines = testing::read_lines(hands());
  const size_t comma = lines[7].find(',');
  lines[7] = lines[7].substr(0, comma) + ",abc" + lines[7].substr(lines[7].find(',', comma + 1));
  testing::write_lines(hands(), lines);
  const std::string msg = expect_failure();
  EXPECT_NE(msg.find("hand_tracking_results.csv: line 8, column 'left_tracking_confidence': 'abc' is not a number"),
            std::string::npos)
      << msg;
}

}  // namespace
}  // namespace egowam::importers

namespace egowam::importers {
namespace {
// Not a test: writes the synthetic recording to $EGOWAM_FIXTURE_DIR for trying the CLI by hand
// (run with --gtest_also_run_disabled_tests --gtest_filter='*WriteSyntheticRecording').
TEST(AriaFixture, DISABLED_WriteSyntheticRecording) {
  const char* dir = std::getenv("EGOWAM_FIXTURE_DIR");
  if (!dir) GTEST_SKIP() << "EGOWAM_FIXTURE_DIR not set";
  SyntheticAria rec;
  rec.image_w = 352;
  rec.image_h = 352;
  rec.right_gaps = {{2.0, 2.6}};
  rec.write(dir);
}
}  // namespace
}  // namespace egowam::importers
