#include "egowam/io/episode_store.h"

#include <Eigen/Geometry>
#include <H5Cpp.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <thread>

#include "egowam/core/error.h"

namespace egowam::io {
namespace {
namespace stdfs = std::filesystem;

// A small episode that fills every key with distinct values (frame- and pixel-dependent).
Episode make_episode(int T = 6, int H = 8, int W = 10, bool optional = true) {
  Episode ep;
  ep.meta.embodiment = "robot";
  ep.meta.task = "pick_cube";
  ep.meta.scene = "table_a";
  ep.meta.fps = 15.0;
  ep.meta.success = 1;
  ep.meta.seed = 1234567890123LL;
  ep.meta.source = "test";
  for (int t = 0; t < T; ++t) ep.t_ns.push_back(1000 + t * int64_t{66666667});
  auto pose_at = [](int t, double phase) {
    Pose T_a_b = Pose::Identity();
    double angle = 0.1 * t + phase;
    T_a_b.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    T_a_b.topRightCorner<3, 1>() = Eigen::Vector3d(0.01 * t, -0.2 + phase, 0.5);
    return T_a_b;
  };
  auto make_camera = [&](int h, int w, bool with_pose, bool extras, int salt) {
    CameraStream cam;
    cam.height = h;
    cam.width = w;
    cam.rgb.resize(static_cast<size_t>(T) * h * w * 3);  // [T, H, W, 3]
    for (size_t i = 0; i < cam.rgb.size(); ++i) cam.rgb[i] = static_cast<uint8_t>((i * 7 + salt) % 251);
    cam.K << 50.0 + salt, 0, w / 2.0, 0, 51.0, h / 2.0, 0, 0, 1;
    if (with_pose)
      for (int t = 0; t < T; ++t) cam.T_world_cam.push_back(pose_at(t, 0.3 * salt));
    if (extras) {
      cam.depth.resize(static_cast<size_t>(T) * h * w);  // [T, H, W]
      cam.segmentation.resize(cam.depth.size());         // [T, H, W]
      for (size_t i = 0; i < cam.depth.size(); ++i) {
        cam.depth[i] = 0.5f + 0.001f * static_cast<float>(i);
        cam.segmentation[i] = static_cast<int32_t>(i % 5) - 1;
      }
    }
    return cam;
  };
  ep.cameras["ego"] = make_camera(H, W, true, optional, 1);
  if (optional) ep.cameras["wrist_left"] = make_camera(H / 2, W / 2, false, false, 2);
  for (int t = 0; t < T; ++t) {
    ep.T_world_ee_left.push_back(pose_at(t, 0.7));
    ep.T_world_ee_right.push_back(pose_at(t, -0.4));
    ep.gripper.push_back(0.1f * t);
    ep.gripper.push_back(1.0f - 0.1f * t);
  }
  if (optional) {
    for (int t = 0; t < T; ++t) {
      ep.tracked.push_back(static_cast<uint8_t>(t % 3 != 1));  // left: untracked every third frame
      ep.tracked.push_back(1);
    }
    ep.num_joints = 3;
    for (int i = 0; i < T * 3; ++i) ep.joints_q.push_back(0.01 * i - 0.5);
    Tracks tracks;
    tracks.num_points = 4;
    for (int i = 0; i < T * 4 * 3; ++i) tracks.xyz_world.push_back(0.25f * static_cast<float>(i));
    for (int i = 0; i < T * 4; ++i) tracks.visible.push_back(static_cast<uint8_t>(i % 2));
    tracks.query_t = {0, 1, 2, T - 1};
    tracks.part = {0, 1, 2, 1};
    ep.tracks = tracks;
  }
  return ep;
}

class EpisodeStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = stdfs::temp_directory_path() /
           ("egowam_io_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    stdfs::remove_all(dir_);
    stdfs::create_directories(dir_);
  }
  void TearDown() override { stdfs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // Writes a valid episode, then lets `edit` change the file with the raw HDF5 API.
  std::string write_then_edit(const std::string& name, const std::function<void(H5::H5File&)>& edit) {
    std::string p = path(name);
    write_episode(p, make_episode());
    H5::H5File file(p, H5F_ACC_RDWR);
    edit(file);
    file.close();
    return p;
  }

  // The message of the egowam::Error thrown by read_episode (empty when none is thrown).
  static std::string read_error(const std::string& p) {
    try {
      read_episode(p);
    } catch (const Error& e) {
      std::string message = e.what();
      EXPECT_EQ(message.find('\n'), std::string::npos) << "multi-line message: " << message;
      return message;
    }
    return "";
  }

  stdfs::path dir_;
};

void expect_same_poses(const PoseList& a, const PoseList& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t t = 0; t < a.size(); ++t) EXPECT_TRUE(a[t] == b[t]) << "frame " << t;
}

TEST_F(EpisodeStoreTest, RoundTripKeepsEveryKey) {
  Episode ep = make_episode();
  write_episode(path("ep.h5"), ep);
  Episode back = read_episode(path("ep.h5"));

  EXPECT_EQ(back.meta.embodiment, "robot");
  EXPECT_EQ(back.meta.task, "pick_cube");
  EXPECT_EQ(back.meta.scene, "table_a");
  EXPECT_EQ(back.meta.fps, 15.0);
  EXPECT_EQ(back.meta.success, 1);
  EXPECT_EQ(back.meta.seed, 1234567890123LL);
  EXPECT_EQ(back.meta.source, "test");
  EXPECT_EQ(back.meta.version, kEpisodeVersion);
  EXPECT_EQ(back.t_ns, ep.t_ns);
  ASSERT_EQ(back.cameras.size(), 2u);
  for (const auto& [name, cam] : ep.cameras) {
    const CameraStream& got = back.cameras.at(name);
    EXPECT_EQ(got.height, cam.height) << name;
    EXPECT_EQ(got.width, cam.width) << name;
    EXPECT_EQ(got.rgb, cam.rgb) << name;
    EXPECT_TRUE(got.K == cam.K) << name;
    expect_same_poses(got.T_world_cam, cam.T_world_cam);
    EXPECT_EQ(got.depth, cam.depth) << name;
    EXPECT_EQ(got.segmentation, cam.segmentation) << name;
  }
  expect_same_poses(back.T_world_ee_left, ep.T_world_ee_left);
  expect_same_poses(back.T_world_ee_right, ep.T_world_ee_right);
  EXPECT_EQ(back.gripper, ep.gripper);
  EXPECT_EQ(back.tracked, ep.tracked);
  EXPECT_EQ(back.num_joints, 3);
  EXPECT_EQ(back.joints_q, ep.joints_q);
  ASSERT_TRUE(back.tracks.has_value());
  EXPECT_EQ(back.tracks->num_points, 4);
  EXPECT_EQ(back.tracks->xyz_world, ep.tracks->xyz_world);
  EXPECT_EQ(back.tracks->visible, ep.tracks->visible);
  EXPECT_EQ(back.tracks->query_t, ep.tracks->query_t);
  EXPECT_EQ(back.tracks->part, ep.tracks->part);
}

TEST_F(EpisodeStoreTest, PosesAreStoredRowMajorAndImagesChunkedPerFrame) {
  Episode ep = make_episode();
  write_episode(path("ep.h5"), ep);
  H5::H5File file(path("ep.h5"), H5F_ACC_RDONLY);
  H5::DataSet poses = file.openDataSet("pose/left/T_world_ee");
  std::vector<double> rows(ep.length() * 16);  // [T, 4, 4]
  poses.read(rows.data(), H5::PredType::NATIVE_DOUBLE);
  // Row-major: element [t, r, c] at t*16 + r*4 + c; translation is column 3.
  EXPECT_EQ(rows[2 * 16 + 0 * 4 + 3], ep.T_world_ee_left[2](0, 3));
  EXPECT_EQ(rows[2 * 16 + 1 * 4 + 0], ep.T_world_ee_left[2](1, 0));
  H5::DataSet rgb = file.openDataSet("camera/ego/rgb");
  H5::DSetCreatPropList dcpl = rgb.getCreatePlist();
  ASSERT_EQ(dcpl.getLayout(), H5D_CHUNKED);
  hsize_t chunk[4];
  dcpl.getChunk(4, chunk);
  EXPECT_EQ(chunk[0], 1u);
  EXPECT_EQ(chunk[1], 8u);
  EXPECT_EQ(chunk[2], 10u);
  EXPECT_EQ(chunk[3], 3u);
  EXPECT_GE(dcpl.getNfilters(), 1);
  std::string format;
  file.openAttribute("format").read(file.openAttribute("format").getStrType(), format);
  EXPECT_EQ(format, "egowam-episode");
}

TEST_F(EpisodeStoreTest, RandomAccessFrameEqualsFullRead) {
  Episode ep = make_episode();
  write_episode(path("ep.h5"), ep);
  EpisodeReader reader(path("ep.h5"));
  EXPECT_EQ(reader.length(), ep.length());
  EXPECT_EQ(reader.camera_names(), (std::vector<std::string>{"ego", "wrist_left"}));
  EXPECT_TRUE(reader.has_depth("ego"));
  EXPECT_FALSE(reader.has_depth("wrist_left"));
  for (const std::string camera : {"ego", "wrist_left"}) {
    const CameraStream& cam = ep.cameras.at(camera);
    const size_t frame = static_cast<size_t>(cam.height) * cam.width * 3;
    for (int64_t t : {int64_t{0}, int64_t{3}, ep.length() - 1}) {
      std::vector<uint8_t> image = reader.rgb(camera, t);  // [H, W, 3]
      std::vector<uint8_t> expected(cam.rgb.begin() + t * frame, cam.rgb.begin() + (t + 1) * frame);
      EXPECT_EQ(image, expected) << camera << " frame " << t;
    }
  }
  const CameraStream& ego = ep.cameras.at("ego");
  const size_t hw = static_cast<size_t>(ego.height) * ego.width;
  std::vector<float> depth = reader.depth("ego", 4);
  EXPECT_EQ(depth, std::vector<float>(ego.depth.begin() + 4 * hw, ego.depth.begin() + 5 * hw));
  std::vector<int32_t> seg = reader.segmentation("ego", 2);
  EXPECT_EQ(seg, std::vector<int32_t>(ego.segmentation.begin() + 2 * hw, ego.segmentation.begin() + 3 * hw));
  // Small arrays come with the reader; images do not.
  EXPECT_TRUE(reader.episode().cameras.at("ego").rgb.empty());
  expect_same_poses(reader.episode().T_world_ee_right, ep.T_world_ee_right);
  EXPECT_THROW(reader.rgb("ego", ep.length()), Error);
  EXPECT_THROW(reader.rgb("wrist_right", 0), Error);
  EXPECT_THROW(reader.depth("wrist_left", 0), Error);
}

TEST_F(EpisodeStoreTest, ReadWithoutImagesKeepsPosesAndSizes) {
  write_episode(path("ep.h5"), make_episode());
  ReadOptions options;
  options.images = false;
  Episode ep = read_episode(path("ep.h5"), options);
  EXPECT_TRUE(ep.cameras.at("ego").rgb.empty());
  EXPECT_TRUE(ep.cameras.at("ego").depth.empty());
  EXPECT_EQ(ep.cameras.at("ego").height, 8);
  EXPECT_EQ(ep.cameras.at("ego").T_world_cam.size(), 6u);
  EXPECT_EQ(ep.T_world_ee_left.size(), 6u);
}

TEST_F(EpisodeStoreTest, MissingOptionalKeysAreListed) {
  write_episode(path("min.h5"), make_episode(4, 6, 6, /*optional=*/false));
  EpisodeReader reader(path("min.h5"));
  std::vector<std::string> missing = reader.missing_optional_keys();
  for (const char* key : {"camera/ego/depth", "camera/ego/segmentation", "camera/wrist_left", "camera/wrist_right",
                          "pose/tracked", "joints/q", "tracks"})
    EXPECT_NE(std::find(missing.begin(), missing.end(), key), missing.end()) << key;
  EXPECT_TRUE(reader.episode().tracked.empty());  // absent: every arm tracked
  EXPECT_FALSE(reader.episode().tracks.has_value());
  EXPECT_EQ(reader.episode().num_joints, 0);
  EXPECT_EQ(read_episode_meta(path("min.h5")).task, "pick_cube");
}

TEST_F(EpisodeStoreTest, MissingFileNamesPath) {
  std::string message = read_error(path("nope.h5"));
  EXPECT_NE(message.find("nope.h5"), std::string::npos) << message;
  EXPECT_NE(message.find("no such file"), std::string::npos) << message;
}

TEST_F(EpisodeStoreTest, NonHdf5FileIsRejected) {
  std::ofstream(path("text.h5")) << "this is not hdf5\n";
  std::string message = read_error(path("text.h5"));
  EXPECT_NE(message.find("text.h5"), std::string::npos) << message;
  EXPECT_NE(message.find("not an HDF5 file"), std::string::npos) << message;
}

TEST_F(EpisodeStoreTest, Hdf5FileWithoutFormatIsNotAnEpisode) {
  {
    H5::H5File file(path("other.h5"), H5F_ACC_TRUNC);
    hsize_t dims[1] = {3};
    file.createDataSet("data", H5::PredType::NATIVE_INT, H5::DataSpace(1, dims));
  }
  std::string message = read_error(path("other.h5"));
  EXPECT_NE(message.find("other.h5"), std::string::npos) << message;
  EXPECT_NE(message.find("not an egowam episode"), std::string::npos) << message;
  EXPECT_NE(message.find("'format'"), std::string::npos) << message;
}

TEST_F(EpisodeStoreTest, WrongFormatAttributeIsNotAnEpisode) {
  std::string p = write_then_edit("fmt.h5", [](H5::H5File& f) {
    f.removeAttr("format");
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    f.createAttribute("format", type, H5::DataSpace(H5S_SCALAR)).write(type, std::string("robomimic"));
  });
  std::string message = read_error(p);
  EXPECT_NE(message.find("'robomimic'"), std::string::npos) << message;
  EXPECT_NE(message.find("fmt.h5"), std::string::npos) << message;
}

TEST_F(EpisodeStoreTest, MissingRequiredKeyNamesKey) {
  for (const char* key : {"gripper", "pose/left/T_world_ee", "camera/ego/K", "time/t_ns", "camera/ego/T_world_cam"}) {
    std::string name = "missing_" + std::to_string(std::hash<std::string>()(key)) + ".h5";
    std::string p = write_then_edit(name, [&](H5::H5File& f) { f.unlink(key); });
    std::string message = read_error(p);
    EXPECT_NE(message.find(name), std::string::npos) << message;
    EXPECT_NE(message.find(std::string("missing required key '") + key + "'"), std::string::npos) << message;
  }
}

TEST_F(EpisodeStoreTest, WrongShapeNamesKeyAndShapes) {
  std::string p = write_then_edit("shape.h5", [](H5::H5File& f) {
    f.unlink("pose/left/T_world_ee");
    hsize_t dims[3] = {6, 4, 3};
    f.createDataSet("pose/left/T_world_ee", H5::PredType::IEEE_F64LE, H5::DataSpace(3, dims));
  });
  std::string message = read_error(p);
  EXPECT_NE(message.find("shape.h5: key 'pose/left/T_world_ee' has shape [6,4,3], expected [6,4,4]"),
            std::string::npos)
      << message;
}

TEST_F(EpisodeStoreTest, LengthMismatchNamesBothKeys) {
  std::string p = write_then_edit("len.h5", [](H5::H5File& f) {
    f.unlink("gripper");
    hsize_t dims[2] = {5, 2};
    f.createDataSet("gripper", H5::PredType::IEEE_F32LE, H5::DataSpace(2, dims));
  });
  std::string message = read_error(p);
  EXPECT_NE(message.find("len.h5: key 'gripper' has 5 frames"), std::string::npos) << message;
  EXPECT_NE(message.find("time/t_ns has 6"), std::string::npos) << message;
}

TEST_F(EpisodeStoreTest, WrongDtypeNamesKeyAndTypes) {
  std::string p = write_then_edit("dtype.h5", [](H5::H5File& f) {
    f.unlink("gripper");
    hsize_t dims[2] = {6, 2};
    f.createDataSet("gripper", H5::PredType::IEEE_F64LE, H5::DataSpace(2, dims));
  });
  std::string message = read_error(p);
  EXPECT_NE(message.find("dtype.h5: key 'gripper' has dtype float64, expected float32"), std::string::npos) << message;
}

TEST_F(EpisodeStoreTest, TrackedMaskValuesAreZeroOrOne) {
  std::string p = write_then_edit("tracked.h5", [](H5::H5File& f) {
    H5::DataSet ds = f.openDataSet("pose/tracked");
    std::vector<uint8_t> values(6 * 2);  // [T, 2]
    ds.read(values.data(), H5::PredType::NATIVE_UINT8);
    values[2 * 4 + 1] = 2;
    ds.write(values.data(), H5::PredType::NATIVE_UINT8);
  });
  std::string message = read_error(p);
  EXPECT_NE(message.find("tracked.h5: key 'pose/tracked' frame 4 (right) has value 2, expected 0 or 1"),
            std::string::npos)
      << message;
}

TEST_F(EpisodeStoreTest, TrackedMaskShapeIsChecked) {
  std::string p = write_then_edit("tracked_shape.h5", [](H5::H5File& f) {
    f.unlink("pose/tracked");
    hsize_t dims[2] = {6, 3};
    f.createDataSet("pose/tracked", H5::PredType::STD_U8LE, H5::DataSpace(2, dims));
  });
  std::string message = read_error(p);
  EXPECT_NE(message.find("tracked_shape.h5: key 'pose/tracked' has shape [6,3], expected [6,2]"), std::string::npos)
      << message;
  // Writing checks the in-memory mask too: its size and its values.
  Episode short_mask = make_episode();
  short_mask.tracked.pop_back();
  try {
    write_episode(path("bad.h5"), short_mask);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("key 'pose/tracked' has 11 values, expected 12"), std::string::npos)
        << e.what();
  }
  Episode bad_value = make_episode();
  bad_value.tracked[0] = 7;
  EXPECT_THROW(write_episode(path("bad.h5"), bad_value), Error);
  EXPECT_FALSE(stdfs::exists(path("bad.h5")));
}

// Overwrites element [t, r, c] of a stored [T,4,4] pose dataset.
void poke_pose(H5::H5File& f, const std::string& key, int t, int r, int c, double value) {
  H5::DataSet ds = f.openDataSet(key);
  std::vector<double> rows(6 * 16);  // [T, 4, 4]
  ds.read(rows.data(), H5::PredType::NATIVE_DOUBLE);
  rows[t * 16 + r * 4 + c] = value;
  ds.write(rows.data(), H5::PredType::NATIVE_DOUBLE);
}

TEST_F(EpisodeStoreTest, NanPoseNamesKeyAndFrame) {
  std::string p = write_then_edit("nan.h5", [](H5::H5File& f) {
    poke_pose(f, "pose/right/T_world_ee", 3, 1, 3, std::numeric_limits<double>::quiet_NaN());
  });
  std::string message = read_error(p);
  EXPECT_NE(message.find("nan.h5: key 'pose/right/T_world_ee' frame 3"), std::string::npos) << message;
  EXPECT_NE(message.find("non-finite"), std::string::npos) << message;
  std::string p_inf = write_then_edit("inf.h5", [](H5::H5File& f) {
    poke_pose(f, "camera/ego/T_world_cam", 0, 0, 0, std::numeric_limits<double>::infinity());
  });
  EXPECT_NE(read_error(p_inf).find("key 'camera/ego/T_world_cam' frame 0"), std::string::npos);
}

TEST_F(EpisodeStoreTest, NonOrthonormalRotationNamesKeyAndFrame) {
  std::string p = write_then_edit("ortho.h5", [](H5::H5File& f) { poke_pose(f, "pose/left/T_world_ee", 5, 0, 0, 1.5); });
  std::string message = read_error(p);
  EXPECT_NE(message.find("ortho.h5: key 'pose/left/T_world_ee' frame 5"), std::string::npos) << message;
}

TEST_F(EpisodeStoreTest, TruncatedFileIsAnError) {
  std::string p = path("trunc.h5");
  write_episode(p, make_episode(6, 32, 32));
  stdfs::resize_file(p, stdfs::file_size(p) / 2);
  std::string message = read_error(p);
  EXPECT_NE(message.find("trunc.h5"), std::string::npos) << message;
}

TEST_F(EpisodeStoreTest, CorruptFileIsAnError) {
  std::string p = path("corrupt.h5");
  write_episode(p, make_episode(6, 32, 32));
  // Overwrite the middle fifth of the file (image chunks dominate it).
  auto size = stdfs::file_size(p);
  {
    std::fstream file(p, std::ios::in | std::ios::out | std::ios::binary);
    file.seekp(static_cast<std::streamoff>(size * 2 / 5));
    std::string junk(size / 5, '\xAB');
    file.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  std::string message = read_error(p);
  EXPECT_NE(message.find("corrupt.h5"), std::string::npos) << message;
}

// A chunk that no longer inflates, read on another thread than the one that opened the file
// (the loader's workers): one error naming the file, key and frame, and nothing from HDF5's own
// error printing, which a thread-safe libhdf5 switches per thread.
TEST_F(EpisodeStoreTest, UnreadableFrameOnAWorkerThreadIsOneErrorAndPrintsNothing) {
  std::string p = path("bad_chunk.h5");
  write_episode(p, make_episode(6, 32, 32));
  EpisodeReader reader(p);  // the small arrays are read and checked here
  const auto size = stdfs::file_size(p);
  {
    std::fstream file(p, std::ios::in | std::ios::out | std::ios::binary);
    file.seekp(static_cast<std::streamoff>(size / 10));
    std::string junk(size - size / 10, '\xAB');
    file.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  std::vector<std::string> errors;
  ::testing::internal::CaptureStderr();
  std::thread worker([&] {
    for (const auto& camera : reader.camera_names())
      for (int64_t t = 0; t < reader.length(); ++t) {
        try {
          reader.rgb(camera, t);
        } catch (const Error& e) {
          errors.push_back(e.what());
        }
      }
  });
  worker.join();
  const std::string printed = ::testing::internal::GetCapturedStderr();
  ASSERT_FALSE(errors.empty()) << "every frame read";
  EXPECT_NE(errors[0].find("bad_chunk.h5: cannot read key 'camera/"), std::string::npos) << errors[0];
  EXPECT_EQ(errors[0].find('\n'), std::string::npos) << errors[0];
  EXPECT_EQ(printed.find("HDF5-DIAG"), std::string::npos) << printed.substr(0, 400);
}

TEST_F(EpisodeStoreTest, InterruptedWriteLeavesNothingAtFinalPath) {
  std::string p = path("ep.h5");
  WriteOptions options;
  options.on_dataset_written = [](const std::string& key) {
    if (key == "camera/ego/rgb") throw std::runtime_error("killed");
  };
  EXPECT_THROW(write_episode(p, make_episode(), options), std::runtime_error);
  EXPECT_FALSE(stdfs::exists(p));
  EXPECT_TRUE(stdfs::is_empty(dir_)) << "temporary file left behind";

  // A complete file already at the final path survives an interrupted rewrite.
  Episode first = make_episode();
  write_episode(p, first);
  Episode second = make_episode();
  second.meta.task = "other";
  EXPECT_THROW(write_episode(p, second, options), std::runtime_error);
  EXPECT_EQ(read_episode_meta(p).task, "pick_cube");
}

TEST_F(EpisodeStoreTest, InconsistentEpisodeIsRejectedBeforeWriting) {
  Episode ep = make_episode();
  ep.cameras.at("ego").rgb.pop_back();
  try {
    write_episode(path("bad.h5"), ep);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("key 'camera/ego/rgb'"), std::string::npos) << e.what();
  }
  Episode nan_ep = make_episode();
  nan_ep.T_world_ee_left[2](0, 3) = std::nan("");
  EXPECT_THROW(write_episode(path("bad.h5"), nan_ep), Error);
  Episode no_ego = make_episode();
  no_ego.cameras.erase("ego");
  EXPECT_THROW(write_episode(path("bad.h5"), no_ego), Error);
  EXPECT_FALSE(stdfs::exists(path("bad.h5")));
}

// An embodiment attribute outside the known set is an error naming file, attribute and value,
// on reading (a tampered file) and on writing.
TEST_F(EpisodeStoreTest, UnknownEmbodimentIsAnError) {
  std::string p = write_then_edit("alien.h5", [](H5::H5File& f) {
    f.removeAttr("embodiment");
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    f.createAttribute("embodiment", type, H5::DataSpace(H5S_SCALAR)).write(type, std::string("alien"));
  });
  std::string message = read_error(p);
  EXPECT_NE(message.find("alien.h5: attribute 'embodiment' = 'alien', expected one of robot, human"),
            std::string::npos) << message;
  EXPECT_THROW(read_episode_meta(p), Error);
  Episode ep = make_episode();
  ep.meta.embodiment = "alien";
  EXPECT_THROW(write_episode(path("alien_write.h5"), ep), Error);
  EXPECT_FALSE(stdfs::exists(path("alien_write.h5")));
}

// A file that cannot be read says why (the system's reason), not "corrupt or truncated?".
TEST_F(EpisodeStoreTest, UnreadableFileSaysPermissionDenied) {
  const std::string p = path("locked.h5");
  write_episode(p, make_episode());
  stdfs::permissions(p, stdfs::perms::none);
  // root reads any file: check as an unprivileged user in a child process.
  std::string message;
  if (geteuid() == 0) {
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    const pid_t child = fork();
    if (child == 0) {
      close(fds[0]);
      std::string text = "no error";
      if (setgid(65534) != 0 || setuid(65534) != 0) {
        text = "SKIP cannot become nobody";
      } else {
        try {
          read_episode(p);
        } catch (const std::exception& e) {
          text = e.what();
        }
      }
      ssize_t ignored = write(fds[1], text.data(), text.size());
      (void)ignored;
      _exit(0);
    }
    close(fds[1]);
    char buffer[1024];
    for (ssize_t n; (n = read(fds[0], buffer, sizeof(buffer))) > 0;) message.append(buffer, static_cast<size_t>(n));
    close(fds[0]);
    waitpid(child, nullptr, 0);
    if (message.rfind("SKIP ", 0) == 0) GTEST_SKIP() << message.substr(5);
  } else {
    message = read_error(p);
  }
  EXPECT_NE(message.find("locked.h5: cannot open: Permission denied"), std::string::npos) << message;
  EXPECT_EQ(message.find("corrupt"), std::string::npos) << message;
}

}  // namespace
}  // namespace egowam::io
