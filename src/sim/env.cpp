#include "egowam/sim/env.h"

#include <Eigen/Dense>
#include <cmath>

#include "egowam/core/error.h"
#include "egowam/geometry/rotation.h"
#include "egowam/sim/demonstrators/trajectory.h"

namespace egowam::sim {
namespace {

Eigen::Matrix4d decode_pose(const float* v) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 3>(0, 0) = geo::rotation_from_ypr(Eigen::Vector3d(v[3], v[4], v[5]));
  T.block<3, 1>(0, 3) = Eigen::Vector3d(v[0], v[1], v[2]);
  return T;
}

}  // namespace

std::array<float, kActionDims> SimEnv::encode(const std::array<Eigen::Matrix4d, 2>& T_cam_ee,
                                              const std::array<double, 2>& gripper) {
  std::array<float, kActionDims> a{};
  for (int arm = 0; arm < 2; ++arm) {
    const Eigen::Vector3d ypr = geo::ypr_from_rotation(T_cam_ee[arm].block<3, 3>(0, 0));
    float* v = a.data() + 7 * arm;
    for (int i = 0; i < 3; ++i) v[i] = static_cast<float>(T_cam_ee[arm](i, 3));
    for (int i = 0; i < 3; ++i) v[3 + i] = static_cast<float>(ypr[i]);
    v[6] = static_cast<float>(gripper[arm]);
  }
  return a;
}

std::array<float, kActionDims> Observation::proprio() const { return SimEnv::encode(T_cam_ee, gripper); }

SimEnv::SimEnv(EnvOptions options) : options_(options) {}
SimEnv::~SimEnv() = default;

Observation SimEnv::reset(const std::string& task, const std::string& split, uint64_t seed) {
  EpisodeSpec spec = split_episode(task, split, seed);
  spec.placement = options_.placement;
  return reset(spec);
}

Observation SimEnv::reset(const EpisodeSpec& spec_in) {
  check(spec_in.embodiment == "robot", "sim: the evaluation environment runs the robot, got embodiment '",
        spec_in.embodiment, "'");
  EpisodeSpec spec = spec_in;
  spec.image_max = std::max(spec.image_max, options_.image_size);
  sim_ = std::make_unique<Simulation>(spec, options_.fps);
  last_target_ = sim_->ee_poses();
  last_grip_ = sim_->grippers();
  return observe();
}

Simulation& SimEnv::simulation() {
  check(sim_ != nullptr, "sim: SimEnv used before reset()");
  return *sim_;
}

Observation SimEnv::observe() {
  Simulation& sim = simulation();
  World& world = sim.world();
  mj_kinematics(world.model(), world.data());
  mj_camlight(world.model(), world.data());
  Observation obs;
  obs.frame = sim.frame();
  obs.t_s = sim.frame() / sim.fps();
  obs.height = obs.width = options_.image_size;
  const int ego = world.camera("ego");
  world.renderer().render(world.data(), ego, obs.width, obs.height, obs.ego_rgb);
  if (options_.wrist) {
    world.renderer().render(world.data(), world.camera("wrist_left"), obs.width, obs.height, obs.wrist_left_rgb);
    world.renderer().render(world.data(), world.camera("wrist_right"), obs.width, obs.height, obs.wrist_right_rgb);
  }
  obs.T_world_cam = world.camera_pose(ego);
  obs.K = world.intrinsics(ego, obs.width, obs.height);
  const Eigen::Matrix4d T_cam_world = obs.T_world_cam.inverse();
  const auto ee = sim.ee_poses();
  for (int a = 0; a < 2; ++a) obs.T_cam_ee[a] = T_cam_world * ee[a];
  obs.gripper = sim.grippers();
  obs.joints = sim.robot()->joints();
  return obs;
}

Observation SimEnv::step(const std::vector<float>& chunk, int k, double horizon_s, double execute_s) {
  Simulation& sim = simulation();
  check(k > 0 && chunk.size() == static_cast<size_t>(k) * kActionDims, "sim: action chunk must be [k, ",
        kActionDims, "] with k = ", k, ", got ", chunk.size(), " values");
  check(horizon_s > 0, "sim: chunk horizon must be positive, got ", horizon_s);
  if (execute_s <= 0 || execute_s > horizon_s) execute_s = horizon_s;
  World& world = sim.world();
  const Eigen::Matrix4d T_world_cam = world.camera_pose(world.camera("ego"));
  // Chunk targets in the world frame; step 0 is the last target executed (time 0).
  std::vector<std::array<Eigen::Matrix4d, 2>> targets(k + 1);
  std::vector<std::array<double, 2>> grips(k + 1);
  targets[0] = last_target_;
  grips[0] = last_grip_;
  for (int i = 0; i < k; ++i)
    for (int a = 0; a < 2; ++a) {
      const float* v = chunk.data() + static_cast<size_t>(i) * kActionDims + 7 * a;
      targets[i + 1][a] = T_world_cam * decode_pose(v);
      grips[i + 1][a] = std::clamp(static_cast<double>(v[6]), 0.0, 1.0);
    }
  const int steps = std::max(1, static_cast<int>(std::lround(execute_s * sim.fps())));
  for (int n = 1; n <= steps && !done(); ++n) {
    // Fractional chunk index of this control step's time.
    const double x = std::min(static_cast<double>(k), (n / sim.fps()) / horizon_s * k);
    const int i = std::min(k - 1, static_cast<int>(std::floor(x)));
    const double s = x - i;
    Command c;
    for (int a = 0; a < 2; ++a) {
      c.T_world_target[a] = interpolate_pose(targets[i][a], targets[i + 1][a], s);
      c.grip[a] = (1 - s) * grips[i][a] + s * grips[i + 1][a];
    }
    c.T_world_head = world.body_pose(world.body("head"));
    // body_pose is in MuJoCo's camera convention for the head mount: reuse it unchanged.
    sim.apply(c);
    sim.advance();
    last_target_ = c.T_world_target;
    last_grip_ = c.grip;
  }
  return observe();
}

int SimEnv::stage() const { return sim_ ? sim_->task().stage() : 0; }
double SimEnv::score() const { return sim_ ? sim_->task().score() : 0.0; }
bool SimEnv::success() const { return sim_ && sim_->success(); }
bool SimEnv::unstable() const { return sim_ && sim_->unstable(); }
bool SimEnv::done() const {
  return !sim_ || success() || unstable() || sim_->frame() / sim_->fps() >= options_.max_duration_s;
}
std::vector<std::string> SimEnv::stage_names() const { return sim_ ? sim_->task().stage_names() : std::vector<std::string>{}; }

}  // namespace egowam::sim
