// The `flow2d` target kind (src/targets/kinds/flow2d_target.cpp): image-plane motion with the
// camera's motion left in, where camera-stabilised 3D flow sees none.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/targets/flow3d.h"
#include "egowam/targets/target_kind.h"

namespace egowam::targets {
namespace {

constexpr int kW = 128, kH = 96;

// A static wall 3 m in front of camera 0 (world = camera 0); the camera at frame t is at
// x = shift * t (world frame), looking along +z.
io::import::PointTracks sliding_camera(double shift) {
  io::import::PointTracks tracks;
  tracks.source = "wall";
  tracks.num_frames = 3;
  tracks.K << 100, 0, 64, 0, 100, 48, 0, 0, 1;
  tracks.width = kW;
  tracks.height = kH;
  std::vector<Eigen::Vector3d> wall;
  for (double x = -1.0; x <= 1.0; x += 0.1)
    for (double y = -0.8; y <= 0.8; y += 0.1) wall.emplace_back(x, y, 3.0);
  tracks.num_points = static_cast<int64_t>(wall.size());
  for (int t = 0; t < 3; ++t) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T(0, 3) = shift * t;
    tracks.T_world_cam.push_back(T);
    for (const auto& p : wall) {
      tracks.xyz.insert(tracks.xyz.end(), {float(p.x()), float(p.y()), float(p.z())});
      tracks.visible.push_back(1);
    }
  }
  return tracks;
}

// The camera slides 0.1 m to the right over two frames: every wall point moves left in the
// image by f * 0.2 / z = 100 * 0.2 / 3 px, i.e. -6.67 / 128 of the width, and not vertically;
// the stabilised 3D flow of the same queries is zero.
TEST(Flow2d, TheCamerasMotionStaysInTheTarget) {
  const TargetKind& kind = target_kind("flow2d");
  ASSERT_EQ(kind.point_dims, 2);
  ASSERT_TRUE(kind.cache_array.empty());
  const PointQuerySampler sample = kind.point_sampler(Config());
  const auto tracks = sliding_camera(0.1);
  const PointQueryTarget f = sample(tracks, 0, 2, 32, 7);
  ASSERT_EQ(f.value.size(), 64u);
  int known = 0;
  for (int q = 0; q < 32; ++q) {
    if (!f.mask[q]) continue;
    ++known;
    EXPECT_NEAR(f.value[2 * q], -100.0 * 0.2 / 3.0 / kW, 1e-5) << q;
    EXPECT_NEAR(f.value[2 * q + 1], 0.0, 1e-6) << q;
  }
  EXPECT_GT(known, 20);
  Flow3dOptions o;
  o.num_queries = 32;
  o.seed = 7;
  const Flow3dTarget stabilised = compute_flow3d(tracks, 0, 2, o);
  for (size_t i = 0; i < stabilised.flow.size(); ++i) EXPECT_NEAR(stabilised.flow[i], 0.0, 1e-6);
  // The same queries as flow3d's (the kinds differ in the target only).
  EXPECT_EQ(f.query_uv, stabilised.query_uv);
  // A still camera: no image motion either.
  const PointQueryTarget still = sample(sliding_camera(0.0), 0, 2, 32, 7);
  for (int q = 0; q < 32; ++q)
    if (still.mask[q]) EXPECT_NEAR(still.value[2 * q], 0.0, 1e-6);
}

// A point that leaves the image by t_future is masked, not given a displacement to nowhere.
TEST(Flow2d, PointsThatLeaveTheImageAreMasked) {
  const PointQuerySampler sample = target_kind("flow2d").point_sampler(Config());
  const PointQueryTarget f = sample(sliding_camera(1.0), 0, 2, 32, 7);  // 2 m: most of the wall leaves
  int masked = 0;
  for (int q = 0; q < 32; ++q) masked += f.mask[q] == 0;
  EXPECT_GT(masked, 0);
  for (int q = 0; q < 32; ++q)
    if (!f.mask[q]) EXPECT_EQ(f.value[2 * q], 0.0f);
  EXPECT_THROW(target_kind("flow2d").point_sampler(Config::from_string("targets: {flow2d: {points: some}}\n")), Error);
}

}  // namespace
}  // namespace egowam::targets
