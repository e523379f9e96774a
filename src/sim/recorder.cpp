#include "egowam/sim/recorder.h"

#include <cmath>

#include "egowam/core/runtime.h"

namespace egowam::sim {
namespace {

void append_camera(Simulation& sim, const std::string& name, const RecordOptions& options, Episode& episode,
                   bool depth) {
  World& world = sim.world();
  const int cam = world.camera(name == "ego" ? "ego" : name);
  CameraStream& stream = episode.cameras[name];
  const int size = options.image_size;
  stream.height = size;
  stream.width = size;
  stream.K = world.intrinsics(cam, size, size);
  stream.T_world_cam.push_back(world.camera_pose(cam));
  std::vector<uint8_t> rgb;
  std::vector<float> z;
  world.renderer().render(world.data(), cam, size, size, rgb, depth ? &z : nullptr);
  stream.rgb.insert(stream.rgb.end(), rgb.begin(), rgb.end());
  if (depth) stream.depth.insert(stream.depth.end(), z.begin(), z.end());
}

}  // namespace

std::string scene_label(const EpisodeSpec& spec) {
  std::string label = spec.scenes;
  if (spec.novel_objects) label += "+novel-objects";
  if (spec.novel_scene) label += "+novel-scene";
  return label;
}

void record_frame(Simulation& sim, const RecordOptions& options, Episode& episode) {
  World& world = sim.world();
  // Poses of bodies and cameras for the commanded head and the current state.
  mj_kinematics(world.model(), world.data());
  mj_camlight(world.model(), world.data());
  episode.t_ns.push_back(static_cast<int64_t>(std::llround(sim.frame() * 1e9 / sim.fps())));
  if (options.images) append_camera(sim, "ego", options, episode, options.depth);
  if (options.images && sim.robot() && options.wrist) {
    append_camera(sim, "wrist_left", options, episode, false);
    append_camera(sim, "wrist_right", options, episode, false);
  }
  const auto ee = sim.ee_poses();
  episode.T_world_ee_left.push_back(ee[0]);
  episode.T_world_ee_right.push_back(ee[1]);
  const auto grip = sim.grippers();
  episode.gripper.push_back(static_cast<float>(grip[0]));
  episode.gripper.push_back(static_cast<float>(grip[1]));
  if (Robot* robot = sim.robot()) {
    const Vector12d q = robot->joints();
    episode.num_joints = kRobotJoints;
    episode.joints_q.insert(episode.joints_q.end(), q.data(), q.data() + kRobotJoints);
  }
}

DemoResult record_demonstration(const EpisodeSpec& spec, const RecordOptions& options) {
  Simulation sim(spec, options.fps);
  // "steady" draws what "default" draws: a seed gives the default episode with only the head changed.
  const std::string draws = spec.style == "steady" ? "default" : spec.style;
  std::mt19937_64 demo_rng(derive_seed(spec.seed, "sim/demo/" + spec.embodiment + "/" + draws));
  auto demo = make_demonstrator(sim.task(), spec.embodiment, spec.style, demo_rng);
  DemoResult result;
  Episode& ep = result.episode;
  ep.meta.embodiment = spec.embodiment;
  ep.meta.task = spec.task;
  ep.meta.scene = scene_label(spec);
  ep.meta.fps = options.fps;
  ep.meta.seed = static_cast<int64_t>(spec.seed);
  ep.meta.source = "sim";
  const int frames = static_cast<int>(std::ceil((demo->duration_s() + options.settle_s) * options.fps));
  // A human hand the script never uses is idle noise (it is not recorded as an action); the
  // robot's idle arm holds its ready pose and stays tracked (no mask written).
  const std::array<bool, 2> used = demo->uses();
  const bool mask = sim.human() && !(used[0] && used[1]);
  std::vector<SimState> states;
  for (int f = 0; f < frames; ++f) {
    sim.apply(demo->command(f / options.fps));
    record_frame(sim, options, ep);
    if (mask) {
      ep.tracked.push_back(used[0] ? 1 : 0);
      ep.tracked.push_back(used[1] ? 1 : 0);
    }
    if (options.tracks.num_points > 0) states.push_back(save_state(sim.world()));
    if (f + 1 < frames) sim.advance();
  }
  sim.world().forward();
  result.success = sim.success();  // an unstable demonstration is a failed one, never written
  result.unstable = sim.unstable();
  result.max_constraints = sim.world().max_constraints_used();
  result.max_stack = sim.world().max_stack_used();
  result.stage = sim.task().stage();
  result.score = sim.task().score();
  ep.meta.success = result.success ? 1 : 0;
  if (options.tracks.num_points > 0 && options.images)
    ep.tracks = ground_truth_tracks(sim.world(), states, sim.world().camera("ego"), options.image_size,
                                    options.image_size, options.tracks, derive_seed(spec.seed, "sim/tracks"));
  return result;
}

}  // namespace egowam::sim
