#include "egowam/importers/tracks_import.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <limits>

#include "egowam/core/error.h"
#include "egowam/geometry/rotation.h"
#include "egowam/geometry/se3.h"
#include "egowam/io/episode_store.h"
#include "egowam/io/npy.h"

namespace egowam::importers {

using namespace io;          // the episode store and datasets the imports write
namespace {
namespace stdfs = std::filesystem;

constexpr int kT = 12, kN = 5;

geo::SE3 cam_at(int f) {
  return geo::SE3(geo::rotation_from_axis_angle(Eigen::Vector3d(0.1, 0.05 * f, 0.3)), Eigen::Vector3d(0.02 * f, 0.1, 1.4));
}
Eigen::Vector3d point_at(int n, int f) { return Eigen::Vector3d(0.1 * n, -0.05 * n + 0.01 * f, 0.8 + 0.002 * f * n); }
// The tracker's world differs from the episode's by this transform: p_trk = T_trk_ep * p_ep.
geo::SE3 T_trk_ep() { return geo::SE3(geo::rotation_from_axis_angle(Eigen::Vector3d(0.5, -0.2, 1.0)), Eigen::Vector3d(1, 2, 3)); }

struct Fixture {
  std::string dir, episode;
  explicit Fixture(const std::string& tag) {
    dir = (stdfs::temp_directory_path() / ("egowam_tracks_" + tag + "_" + std::to_string(getpid()))).string();
    stdfs::remove_all(dir);
    stdfs::create_directories(dir);
    Episode ep;
    ep.meta.embodiment = "human";
    ep.meta.fps = 30;
    CameraStream& cam = ep.cameras["ego"];
    cam.width = 4;
    cam.height = 3;
    cam.rgb.assign(kT * 4 * 3 * 3, 7);
    for (int f = 0; f < kT; ++f) {
      ep.t_ns.push_back(1'000'000'000 + f * 33'333'333LL);
      cam.T_world_cam.push_back(cam_at(f).matrix());
      ep.T_world_ee_left.push_back(Pose::Identity());
      ep.T_world_ee_right.push_back(Pose::Identity());
      ep.gripper.push_back(0);
      ep.gripper.push_back(0);
    }
    episode = dir + "/ep.h5";
    write_episode(episode, ep);
  }
  ~Fixture() { stdfs::remove_all(dir); }

  // SpaTrackerV2 output for episode frames 0, stride, 2*stride, ...
  std::string write_spatracker(int stride, double camera_shift_m = 0, int shift_frame = -1) const {
    const int T = (kT - 1) / stride + 1;
    std::vector<double> coords, extr, vis;
    for (int i = 0; i < T; ++i) {
      const int f = i * stride;
      for (int n = 0; n < kN; ++n) {
        const Eigen::Vector3d p = T_trk_ep() * point_at(n, f);
        coords.insert(coords.end(), {p.x(), p.y(), p.z()});
        vis.push_back(n == 4 && i == 1 ? 0.0 : 1.0);  // point 4 hidden at tracker frame 1
      }
      geo::SE3 T_trk_cam = T_trk_ep() * cam_at(f);
      if (i == shift_frame) T_trk_cam.t.x() += camera_shift_m;
      const Eigen::Matrix4d w2c = T_trk_cam.inverse().matrix();
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) extr.push_back(w2c(r, c));
    }
    std::map<std::string, NpyArray> npz;
    npz["coords"] = NpyArray::from_double(NpyDtype::kF32, {T, kN, 3}, coords);
    npz["extrinsics"] = NpyArray::from_double(NpyDtype::kF32, {T, 4, 4}, extr);
    npz["visibs"] = NpyArray::from_double(NpyDtype::kBool, {T, kN}, vis);
    npz["intrinsics"] = NpyArray::from_double(NpyDtype::kF32, {T, 3, 3}, std::vector<double>(T * 9, 1.0));
    npz["depths"] = NpyArray::from_double(NpyDtype::kF32, {T, 3, 4}, std::vector<double>(T * 12, 1.0));
    const std::string path = dir + "/result.npz";
    write_npz(path, npz, true);
    return path;
  }
};

TEST(TracksImport, SpaTrackerAlignedByIndexIntoEpisodeWorld) {
  Fixture fx("spa");
  TracksImportOptions o;
  o.tracker = "spatracker2";
  o.files = {fx.write_spatracker(1)};
  o.episode = fx.episode;
  const TracksImportSummary s = import_tracks(o);
  EXPECT_EQ(s.tracker_frames, kT);
  EXPECT_LT(s.max_position_error_m, 1e-4);
  const Episode ep = read_episode(fx.episode);
  ASSERT_TRUE(ep.tracks);
  ASSERT_EQ(ep.tracks->num_points, kN);
  for (int f = 0; f < kT; ++f)
    for (int n = 0; n < kN; ++n) {
      const bool vis = !(n == 4 && f == 1);
      EXPECT_EQ(ep.tracks->visible[f * kN + n], vis ? 1 : 0);
      if (!vis) continue;
      const Eigen::Vector3d got(ep.tracks->xyz_world[(f * kN + n) * 3], ep.tracks->xyz_world[(f * kN + n) * 3 + 1],
                                ep.tracks->xyz_world[(f * kN + n) * 3 + 2]);
      EXPECT_LT((got - point_at(n, f)).norm(), 1e-5) << f << " " << n;
    }
  EXPECT_EQ(ep.tracks->query_t[0], 0);
  // Everything else in the episode is kept.
  EXPECT_EQ(ep.cameras.at("ego").rgb[5], 7);
}

TEST(TracksImport, StrideInterpolatesBetweenTrackerFrames) {
  Fixture fx("stride");
  TracksImportOptions o;
  o.tracker = "spatracker2";
  o.files = {fx.write_spatracker(2)};  // tracker frames at episode frames 0, 2, ..., 10
  o.episode = fx.episode;
  o.stride = 2;
  const TracksImportSummary s = import_tracks(o);
  EXPECT_EQ(s.tracker_frames, 6);
  EXPECT_EQ(s.episode_frames_covered, 11);  // frame 11 lies past the last tracker frame
  const Episode ep = read_episode(fx.episode, {.images = false});
  // Frame 3 lies between tracker frames 1 (ep 2) and 2 (ep 4); the points move linearly.
  const Eigen::Vector3d got(ep.tracks->xyz_world[(3 * kN + 2) * 3], ep.tracks->xyz_world[(3 * kN + 2) * 3 + 1],
                            ep.tracks->xyz_world[(3 * kN + 2) * 3 + 2]);
  EXPECT_LT((got - point_at(2, 3)).norm(), 1e-5);
  EXPECT_EQ(ep.tracks->visible[3 * kN + 4], 0);   // hidden at one neighbour (tracker frame 1)
  EXPECT_EQ(ep.tracks->visible[11 * kN + 0], 0);  // outside the tracked span
}

TEST(TracksImport, CameraMismatchIsAnError) {
  Fixture fx("mismatch");
  TracksImportOptions o;
  o.tracker = "spatracker2";
  o.files = {fx.write_spatracker(1, 0.05, 7)};  // tracker camera 7 is 5 cm off
  o.episode = fx.episode;
  try {
    import_tracks(o);
    FAIL() << "mismatch accepted";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("result.npz: key 'extrinsics' frame 7: camera differs from"), std::string::npos) << msg;
    EXPECT_NE(msg.find("frame 7 by 50"), std::string::npos) << msg;
  }
  EXPECT_FALSE(read_episode(fx.episode, {.images = false}).tracks) << "episode changed despite the error";
  // A looser tolerance accepts it.
  o.max_position_error_m = 0.1;
  EXPECT_NO_THROW(import_tracks(o));
}

TEST(TracksImport, Track4WorldByTimestampsWithNaN) {
  Fixture fx("t4w");
  const int T = 6;  // tracker frames at episode frames 3..8
  std::vector<double> pts, c2w;
  for (int i = 0; i < T; ++i) {
    const int f = 3 + i;
    for (int n = 0; n < kN; ++n) {
      Eigen::Vector3d p = T_trk_ep() * point_at(n, f);
      if (n == 1 && i == 2) p.setConstant(std::numeric_limits<double>::quiet_NaN());
      pts.insert(pts.end(), {p.x(), p.y(), p.z()});
    }
    const Eigen::Matrix4d M = (T_trk_ep() * cam_at(f)).matrix();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) c2w.push_back(M(r, c));
  }
  write_npy(fx.dir + "/trajectory_all_pointmap.npy", NpyArray::from_double(NpyDtype::kF32, {T, kN, 3}, pts));
  write_npy(fx.dir + "/c2w.npy", NpyArray::from_double(NpyDtype::kF64, {T, 4, 4}, c2w));
  {
    std::ofstream ts(fx.dir + "/times.txt");
    for (int i = 0; i < T; ++i) ts << 1'000'000'000 + (3 + i) * 33'333'333LL + 1000 << "\n";  // 1 us off
  }
  TracksImportOptions o;
  o.tracker = "track4world";
  o.files = {fx.dir};
  o.episode = fx.episode;
  o.align = "timestamps";
  o.timestamps = fx.dir + "/times.txt";
  import_tracks(o);
  const Episode ep = read_episode(fx.episode, {.images = false});
  EXPECT_EQ(ep.tracks->visible[0 * kN + 0], 0);  // before the tracked span
  EXPECT_EQ(ep.tracks->visible[3 * kN + 0], 1);
  EXPECT_EQ(ep.tracks->visible[5 * kN + 1], 0);  // NaN
  EXPECT_EQ(ep.tracks->query_t[0], 3);
  const Eigen::Vector3d got(ep.tracks->xyz_world[(6 * kN + 3) * 3], ep.tracks->xyz_world[(6 * kN + 3) * 3 + 1],
                            ep.tracks->xyz_world[(6 * kN + 3) * 3 + 2]);
  EXPECT_LT((got - point_at(3, 6)).norm(), 1e-5);

  // A timestamp with no episode frame near it.
  {
    std::ofstream ts(fx.dir + "/times.txt");
    for (int i = 0; i < T; ++i) ts << 1'000'000'000 + (3 + i) * 33'333'333LL + (i == 4 ? 15'000'000 : 0) << "\n";
  }
  try {
    import_tracks(o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("times.txt: line 5: tracker frame 4"), std::string::npos) << e.what();
  }
}

TEST(TracksImport, MissingKeyNamesTheFile) {
  Fixture fx("missing");
  std::map<std::string, NpyArray> npz;
  npz["coords"] = NpyArray::from_double(NpyDtype::kF32, {2, 1, 3}, std::vector<double>(6, 0.0));
  write_npz(fx.dir + "/bad.npz", npz);
  TracksImportOptions o;
  o.tracker = "spatracker2";
  o.files = {fx.dir + "/bad.npz"};
  o.episode = fx.episode;
  try {
    import_tracks(o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.npz: SpaTrackerV2 result lacks key 'extrinsics'"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace egowam::importers
