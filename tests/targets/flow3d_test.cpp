#include "egowam/targets/flow3d.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>

#include "egowam/core/error.h"
#include "egowam/io/npy.h"

namespace egowam::targets {
namespace {

constexpr int kW = 128, kH = 96;

Eigen::Matrix3d intrinsics() {
  Eigen::Matrix3d K;
  K << 100, 0, 64, 0, 100, 48, 0, 0, 1;
  return K;
}

Pose pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Pose T = Pose::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}

Eigen::Matrix3d yaw(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }
Eigen::Matrix3d roll(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

// A wall of points 3 m in front of the initial camera (world = camera 0), seen by a camera
// whose pose at frame t is camera(t). The wall may be moved rigidly by object(t).
io::import::PointTracks make_scene(int frames, const std::function<Pose(int)>& camera,
                       const std::function<Pose(int)>& object = [](int) { return Pose::Identity(); }) {
  io::import::PointTracks tracks;
  tracks.source = "scene";
  tracks.num_frames = frames;
  tracks.K = intrinsics();
  tracks.width = kW;
  tracks.height = kH;
  std::vector<Eigen::Vector3d> base;
  for (double x = -2.0; x <= 2.0; x += 0.1)
    for (double y = -1.5; y <= 1.5; y += 0.1) base.emplace_back(x, y, 3.0);
  tracks.num_points = static_cast<int64_t>(base.size());
  for (int t = 0; t < frames; ++t) {
    tracks.T_world_cam.push_back(camera(t));
    const Pose O = object(t);
    for (const auto& p : base) {
      const Eigen::Vector3d w = O.topLeftCorner<3, 3>() * p + O.topRightCorner<3, 1>();
      tracks.xyz.insert(tracks.xyz.end(), {float(w.x()), float(w.y()), float(w.z())});
      tracks.visible.push_back(1);
    }
  }
  return tracks;
}

// The same tracks re-expressed in each frame's camera.
io::import::PointTracks to_camera_frame(io::import::PointTracks tracks) {
  for (int64_t t = 0; t < tracks.num_frames; ++t) {
    const Pose T_cam_world = tracks.T_world_cam[t].inverse();
    for (int64_t i = 0; i < tracks.num_points; ++i) {
      float* p = &tracks.xyz[(t * tracks.num_points + i) * 3];
      Eigen::Vector3d c = T_cam_world.topLeftCorner<3, 3>() * Eigen::Vector3d(p[0], p[1], p[2]) +
                          T_cam_world.topRightCorner<3, 1>();
      p[0] = float(c.x()), p[1] = float(c.y()), p[2] = float(c.z());
    }
  }
  tracks.frame = io::import::TrackFrame::kCamera;
  return tracks;
}

double max_flow(const Flow3dTarget& f) {
  double m = 0;
  for (size_t q = 0; q < f.mask.size(); ++q)
    if (f.mask[q]) m = std::max(m, Eigen::Vector3d(f.flow[q * 3], f.flow[q * 3 + 1], f.flow[q * 3 + 2]).norm());
  return m;
}

int valid(const Flow3dTarget& f) {
  int n = 0;
  for (uint8_t m : f.mask) n += m;
  return n;
}

// points: scene never queries the agent's own body; without recorded parts it is an error.
TEST(Flow3d, SceneOnlyQueriesNeverLieOnTheAgent) {
  io::import::PointTracks tracks = make_scene(10, [](int) { return Pose::Identity(); });
  Flow3dOptions scene;
  scene.scene_only = true;
  EXPECT_THROW(compute_flow3d(tracks, 1, 8, scene), Error);  // no parts recorded
  tracks.part.resize(tracks.num_points);
  for (int64_t i = 0; i < tracks.num_points; ++i)  // every third point the agent's
    tracks.part[i] = static_cast<uint8_t>(i % 3 == 0 ? TrackPart::kAgent : TrackPart::kStatic);
  const Flow3dTarget all = compute_flow3d(tracks, 1, 8, {});
  const Flow3dTarget only = compute_flow3d(tracks, 1, 8, scene);
  int agent_all = 0;
  for (int32_t i : all.point_index) agent_all += i >= 0 && i % 3 == 0;
  EXPECT_GT(agent_all, 30);  // uniform over the image: about a third
  EXPECT_EQ(valid(only), 256);
  for (int32_t i : only.point_index) EXPECT_NE(i % 3, 0) << i;
}

TEST(Flow3d, StaticSceneSeenByAMovingCameraHasNearZeroFlow) {
  // Walking head: translation and rotation that change every frame.
  auto camera = [](int t) { return pose(yaw(0.02 * t) * roll(0.01 * t), Eigen::Vector3d(0.03 * t, 0.01 * t, 0.02 * t)); };
  io::import::PointTracks world = make_scene(20, camera);
  for (const io::import::PointTracks& tracks : {world, to_camera_frame(world)}) {
    Flow3dTarget f = compute_flow3d(tracks, 2, 17, {});
    EXPECT_EQ(valid(f), 256);
    EXPECT_LT(max_flow(f), 1e-3);  // below 1 mm
    Flow3dOptions raw;
    raw.stabilise = false;
    EXPECT_GT(max_flow(compute_flow3d(tracks, 2, 17, raw)), 0.1);  // ego-motion dominates unstabilised
  }
}

TEST(Flow3d, PureHeadRotationIsZeroAfterStabilisationAndNotBefore) {
  auto camera = [](int t) { return pose(yaw(0.03 * t), Eigen::Vector3d(0.2, 0.1, 0.0)); };  // fixed centre
  io::import::PointTracks tracks = to_camera_frame(make_scene(10, camera));
  Flow3dTarget stabilised = compute_flow3d(tracks, 0, 9, {});
  EXPECT_GT(valid(stabilised), 200);
  EXPECT_LT(max_flow(stabilised), 1e-3);
  Flow3dOptions raw;
  raw.stabilise = false;
  Flow3dTarget before = compute_flow3d(tracks, 0, 9, raw);
  // 0.27 rad at ~3 m moves points by roughly 0.8 m in the camera.
  EXPECT_GT(max_flow(before), 0.5);
}

TEST(Flow3d, KnownRigidObjectMotionGivesItsDisplacement) {
  auto camera = [](int t) { return pose(yaw(-0.01 * t), Eigen::Vector3d(0.02 * t, 0.0, -0.01 * t)); };
  const Eigen::Vector3d shift(0.1, -0.05, 0.2);
  const Eigen::Matrix3d spin = roll(0.1);
  auto object = [&](int t) { return t >= 5 ? pose(spin, shift) : Pose::Identity(); };
  io::import::PointTracks tracks = make_scene(10, camera, object);
  Flow3dTarget f = compute_flow3d(tracks, 1, 8, {});
  ASSERT_EQ(valid(f), 256);
  const Pose T_cam_world = tracks.T_world_cam[1].inverse();
  const Eigen::Matrix3d R_cam_world = T_cam_world.topLeftCorner<3, 3>();
  for (int q = 0; q < 256; ++q) {
    const int64_t i = f.point_index[q];
    const Eigen::Vector3d p = tracks.point(1, i).cast<double>();  // world, before the motion
    const Eigen::Vector3d expected = R_cam_world * (spin * p + shift - p);
    const Eigen::Vector3d got(f.flow[q * 3], f.flow[q * 3 + 1], f.flow[q * 3 + 2]);
    EXPECT_LT((got - expected).norm(), 1e-5) << "query " << q;
    // X_t is the point in the camera at t and projects onto the query pixel.
    const Eigen::Vector3d x_cam(f.xyz_cam[q * 3], f.xyz_cam[q * 3 + 1], f.xyz_cam[q * 3 + 2]);
    Eigen::Vector2d uv;
    ASSERT_TRUE(project(tracks.K, kW, kH, x_cam, &uv));
    EXPECT_NEAR(uv.x(), f.query_uv[q * 2], 1e-3);
    EXPECT_NEAR(uv.y(), f.query_uv[q * 2 + 1], 1e-3);
  }
}

TEST(Flow3d, PointsLostByTheHorizonAreMaskedAndInvisibleOnesNeverQueried) {
  io::import::PointTracks tracks = make_scene(6, [](int t) { return pose(yaw(0.0), Eigen::Vector3d(0.01 * t, 0, 0)); });
  const int64_t N = tracks.num_points;
  // Even points are lost at frame 5; every third point is invisible at frame 0; point 7 is NaN at 5.
  for (int64_t i = 0; i < N; ++i) {
    if (i % 2 == 0) tracks.visible[5 * N + i] = 0;
    if (i % 3 == 0) tracks.visible[i] = 0;
  }
  tracks.xyz[(5 * N + 7) * 3] = std::nanf("");
  Flow3dOptions opt;
  opt.num_queries = 400;
  Flow3dTarget f = compute_flow3d(tracks, 0, 5, opt);
  int masked = 0;
  bool saw7 = false;
  for (int q = 0; q < opt.num_queries; ++q) {
    const int64_t i = f.point_index[q];
    ASSERT_GE(i, 0);
    EXPECT_NE(i % 3, 0) << "invisible at t but queried";
    const bool lost = i % 2 == 0 || i == 7;
    saw7 |= i == 7;
    EXPECT_EQ(f.mask[q], lost ? 0 : 1) << i;
    if (lost) {
      ++masked;
      EXPECT_EQ(f.flow[q * 3], 0.f);
    }
  }
  EXPECT_GT(masked, 100);
  // Fewer candidates than queries: the rest is padding, masked with index -1.
  opt.num_queries = 2000;
  Flow3dTarget padded = compute_flow3d(tracks, 0, 5, opt);
  int padding = 0;
  for (int q = 0; q < opt.num_queries; ++q)
    if (padded.point_index[q] < 0) {
      ++padding;
      EXPECT_EQ(padded.mask[q], 0);
    }
  EXPECT_GT(padding, 0);
  (void)saw7;
}

TEST(Flow3d, QueriesAreUniformOverTheImageNotOverThePoints) {
  // 2000 points packed in the top-left 16x12 px block, 300 spread over the rest.
  io::import::PointTracks tracks;
  tracks.source = "cluster";
  tracks.num_frames = 2;
  tracks.K = intrinsics();
  tracks.width = kW;
  tracks.height = kH;
  tracks.T_world_cam = {Pose::Identity(), Pose::Identity()};
  std::vector<Eigen::Vector2d> pixels;
  for (int i = 0; i < 2000; ++i) pixels.emplace_back(16.0 * (i % 50) / 50.0, 12.0 * (i / 50) / 40.0);
  for (int i = 0; i < 300; ++i) pixels.emplace_back(std::fmod(i * 37.3, kW), std::fmod(i * 13.7, kH));
  tracks.num_points = static_cast<int64_t>(pixels.size());
  for (int t = 0; t < 2; ++t)
    for (const auto& uv : pixels) {
      const double z = 2.0;
      tracks.xyz.insert(tracks.xyz.end(), {float((uv.x() - 64) / 100 * z), float((uv.y() - 48) / 100 * z), float(z)});
      tracks.visible.push_back(1);
    }
  Flow3dOptions opt;
  opt.num_queries = 100;
  Flow3dTarget f = compute_flow3d(tracks, 0, 1, opt);
  int in_cluster = 0;
  for (int q = 0; q < 100; ++q) in_cluster += f.point_index[q] < 2000;
  // Sampling by point would put ~87 of 100 there; by area about 2 (plus nearest-neighbour spill).
  EXPECT_LT(in_cluster, 25);
  // Deterministic for a seed, different for another.
  EXPECT_EQ(compute_flow3d(tracks, 0, 1, opt).point_index, f.point_index);
  opt.seed = 5;
  EXPECT_NE(compute_flow3d(tracks, 0, 1, opt).point_index, f.point_index);
}

TEST(Flow3d, LoadsSpaTrackerAndTrack4WorldFiles) {
  auto camera = [](int t) { return pose(yaw(0.02 * t), Eigen::Vector3d(0.05 * t, 0, 0)); };
  io::import::PointTracks scene = make_scene(8, camera);
  const int64_t T = scene.num_frames, N = scene.num_points;
  std::vector<double> extrinsics, c2w, intr;
  for (int64_t t = 0; t < T; ++t) {
    const Pose w2c = scene.T_world_cam[t].inverse();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) {
        extrinsics.push_back(w2c(r, c));
        c2w.push_back(scene.T_world_cam[t](r, c));
      }
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) intr.push_back(scene.K(r, c));
  }
  const auto dir = std::filesystem::temp_directory_path() / "egowam_flow3d_test";
  std::filesystem::create_directories(dir);
  std::vector<double> vis(scene.visible.begin(), scene.visible.end());
  std::map<std::string, io::NpyArray> npz = {
      {"coords", io::NpyArray::from_float({T, N, 3}, scene.xyz)},
      {"extrinsics", io::NpyArray::from_double(io::NpyDtype::kF64, {T, 4, 4}, extrinsics)},
      {"intrinsics", io::NpyArray::from_double(io::NpyDtype::kF32, {T, 3, 3}, intr)},
      {"visibs", io::NpyArray::from_double(io::NpyDtype::kBool, {T, N}, vis)},
      {"depths", io::NpyArray::from_float({T, kH, kW}, std::vector<float>(T * kH * kW, 1.f))},
  };
  const std::string spa = (dir / "spatracker.npz").string();
  io::write_npz(spa, npz, true);
  io::import::PointTracks loaded = io::import::load_spatracker_npz(spa);
  EXPECT_EQ(loaded.width, kW);
  EXPECT_EQ(loaded.height, kH);
  EXPECT_LT((loaded.T_world_cam[3] - scene.T_world_cam[3]).norm(), 1e-9);
  EXPECT_LT(max_flow(compute_flow3d(loaded, 0, 7, {})), 1e-3);

  std::vector<float> traj = scene.xyz;
  for (int64_t i = 0; i < N; i += 2) traj[(7 * N + i) * 3 + 1] = std::nanf("");  // untracked at 7
  io::write_npy((dir / "trajectory_all_pointmap.npy").string(), io::NpyArray::from_float({T, N, 3}, traj));
  io::write_npy((dir / "c2w.npy").string(), io::NpyArray::from_double(io::NpyDtype::kF32, {T, 4, 4}, c2w));
  io::import::PointTracks t4w = io::import::load_track4world((dir / "trajectory_all_pointmap.npy").string(), (dir / "c2w.npy").string(),
                                     scene.K, kW, kH);
  Flow3dTarget f = compute_flow3d(t4w, 0, 7, {});
  EXPECT_LT(max_flow(f), 1e-3);  // float32 c2w is enough for sub-mm
  for (int q = 0; q < 256; ++q) EXPECT_EQ(f.mask[q], f.point_index[q] % 2 == 0 ? 0 : 1);

  // A missing key and a mismatched c2w fail naming the file.
  npz.erase("extrinsics");
  io::write_npz(spa, npz);
  try {
    io::import::load_spatracker_npz(spa);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("lacks key 'extrinsics'"), std::string::npos) << e.what();
  }
  io::write_npy((dir / "c2w.npy").string(), io::NpyArray::from_double(io::NpyDtype::kF32, {T - 1, 4, 4},
                                                                       std::vector<double>((T - 1) * 16, 0.0)));
  EXPECT_THROW(io::import::load_track4world((dir / "trajectory_all_pointmap.npy").string(), (dir / "c2w.npy").string(), scene.K,
                                kW, kH),
               Error);
}

}  // namespace
}  // namespace egowam::targets
