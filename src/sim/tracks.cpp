#include "egowam/sim/tracks.h"

#include <Eigen/Geometry>
#include <random>

#include "egowam/core/error.h"

namespace egowam::sim {

SimState save_state(const World& world) {
  const mjModel* m = world.model();
  const mjData* d = world.data();
  SimState s;
  s.qpos.assign(d->qpos, d->qpos + m->nq);
  s.mocap_pos.assign(d->mocap_pos, d->mocap_pos + 3 * m->nmocap);
  s.mocap_quat.assign(d->mocap_quat, d->mocap_quat + 4 * m->nmocap);
  return s;
}

void restore_kinematics(World& world, const SimState& s) {
  const mjModel* m = world.model();
  mjData* d = world.data();
  std::copy(s.qpos.begin(), s.qpos.end(), d->qpos);
  std::copy(s.mocap_pos.begin(), s.mocap_pos.end(), d->mocap_pos);
  std::copy(s.mocap_quat.begin(), s.mocap_quat.end(), d->mocap_quat);
  mj_kinematics(m, d);
  mj_camlight(m, d);
}

namespace {

// Distance to the first surface along unit direction `dir` from `origin`; -1 if none.
double cast(const World& world, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, int& geom) {
  return mj_ray(world.model(), world.data(), origin.data(), dir.data(), nullptr, 1, -1, &geom);
}

}  // namespace

TrackPart track_part(const World& world, int body) {
  const mjModel* m = world.model();
  const char* name = mj_id2name(m, mjOBJ_BODY, body);
  const std::string n = name ? name : "";
  // The agent: the robot's arms and jaws (left_*, right_*), the human's hands (hand_*).
  if (n.rfind("left_", 0) == 0 || n.rfind("right_", 0) == 0 || n.rfind("hand_", 0) == 0) return TrackPart::kAgent;
  // A body that moves on a joint of its own or of a body above it: a task object.
  for (int b = body; b > 0; b = m->body_parentid[b])
    if (m->body_dofnum[b] > 0) return TrackPart::kObject;
  return TrackPart::kStatic;
}

Tracks ground_truth_tracks(World& world, const std::vector<SimState>& states, int camera, int width, int height,
                           const TrackOptions& options, uint64_t seed, std::vector<int>* body_ids) {
  check(options.num_points > 0 && options.query_every > 0, "sim: tracks need num_points > 0 and query_every > 0, got ",
        options.num_points, ", ", options.query_every);
  const int T = static_cast<int>(states.size());
  const int N = options.num_points;
  const int num_queries = std::max(1, (T + options.query_every - 1) / options.query_every);
  const Eigen::Matrix3d K = world.intrinsics(camera, width, height);
  const Eigen::Matrix3d K_inv = K.inverse();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);

  Tracks tracks;
  tracks.num_points = N;
  tracks.query_t.resize(N);
  tracks.xyz_world.assign(static_cast<size_t>(T) * N * 3, 0.0f);
  tracks.visible.assign(static_cast<size_t>(T) * N, 0);
  std::vector<int> body(N, 0);
  std::vector<Eigen::Vector3d> p_body(N, Eigen::Vector3d::Zero());  // point in its body's frame

  // Query: sample pixels at each query frame and attach the hit surface point to its body.
  for (int q = 0; q < num_queries; ++q) {
    const int t_query = std::min(T - 1, q * options.query_every);
    restore_kinematics(world, states[t_query]);
    const Eigen::Matrix4d T_world_cam = world.camera_pose(camera);
    const Eigen::Vector3d origin = T_world_cam.block<3, 1>(0, 3);
    for (int i = q * N / num_queries; i < (q + 1) * N / num_queries; ++i) {
      tracks.query_t[i] = t_query;
      for (int attempt = 0; attempt < 50; ++attempt) {
        const Eigen::Vector3d pixel(u01(rng) * width, u01(rng) * height, 1.0);
        const Eigen::Vector3d dir = (T_world_cam.block<3, 3>(0, 0) * (K_inv * pixel)).normalized();
        int geom = -1;
        const double dist = cast(world, origin, dir, geom);
        if (geom < 0 || dist < 0) continue;
        body[i] = world.model()->geom_bodyid[geom];
        const Eigen::Matrix4d T_world_body = world.body_pose(body[i]);
        const Eigen::Vector3d p_world = origin + dist * dir;
        p_body[i] = T_world_body.block<3, 3>(0, 0).transpose() * (p_world - T_world_body.block<3, 1>(0, 3));
        break;
      }
    }
  }
  // Follow: every point through every frame, with visibility from the camera at that frame.
  for (int t = 0; t < T; ++t) {
    restore_kinematics(world, states[t]);
    const Eigen::Matrix4d T_world_cam = world.camera_pose(camera);
    const Eigen::Matrix3d R_cam_world = T_world_cam.block<3, 3>(0, 0).transpose();
    const Eigen::Vector3d origin = T_world_cam.block<3, 1>(0, 3);
    for (int i = 0; i < N; ++i) {
      const Eigen::Matrix4d T_world_body = world.body_pose(body[i]);
      const Eigen::Vector3d p_world = T_world_body.block<3, 3>(0, 0) * p_body[i] + T_world_body.block<3, 1>(0, 3);
      const size_t k = static_cast<size_t>(t) * N + i;
      for (int c = 0; c < 3; ++c) tracks.xyz_world[3 * k + c] = static_cast<float>(p_world[c]);
      const Eigen::Vector3d p_cam = R_cam_world * (p_world - origin);
      if (p_cam.z() <= 1e-3) continue;
      const Eigen::Vector3d uv = K * (p_cam / p_cam.z());
      if (uv.x() < 0 || uv.x() >= width || uv.y() < 0 || uv.y() >= height) continue;
      const double range = (p_world - origin).norm();
      int geom = -1;
      const double hit = cast(world, origin, (p_world - origin) / range, geom);
      tracks.visible[k] = (geom >= 0 && hit > range - 0.01) ? 1 : 0;
    }
  }
  tracks.part.resize(N);
  for (int i = 0; i < N; ++i) tracks.part[i] = static_cast<uint8_t>(track_part(world, body[i]));
  if (body_ids) *body_ids = body;
  return tracks;
}

}  // namespace egowam::sim
