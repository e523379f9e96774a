#include "egowam/sim/bench.h"

#include <chrono>
#include <sstream>

#include "egowam/core/log.h"
#include "egowam/sim/kinematics.h"
#include "egowam/sim/recorder.h"
#include "egowam/sim/renderer.h"

namespace egowam::sim {
namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

std::string bench_sim(const SimBenchOptions& o) {
  std::ostringstream report;
  report.precision(4);
  // Physics: a full robot demonstration without rendering (contacts, IK and servos included).
  {
    EpisodeSpec spec;
    spec.seed = 7;
    Simulation sim(spec);
    std::mt19937_64 rng(1);
    auto demo = make_demonstrator(sim.task(), "robot", "default", rng);
    const int frames = static_cast<int>(demo->duration_s() * sim.fps());
    const auto start = std::chrono::steady_clock::now();
    for (int f = 0; f < frames; ++f) {
      sim.apply(demo->command(f / sim.fps()));
      sim.advance();
    }
    const double s = seconds_since(start);
    const double steps = static_cast<double>(frames) * sim.world().substeps_per_frame(sim.fps());
    report << "| physics (robot cup-on-saucer, timestep " << sim.world().model()->opt.timestep * 1e3
           << " ms, incl. IK) | " << steps / s << " steps/s |\n";
  }
  // Rendering: one camera frame at several sizes, robot lab scene.
  for (int size : {o.image_size, 96, 256}) {
    EpisodeSpec spec;
    spec.image_max = 256;
    Simulation sim(spec);
    World& world = sim.world();
    std::vector<uint8_t> rgb;
    world.renderer().render(world.data(), world.camera("ego"), size, size, rgb);  // warm-up
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < o.render_frames; ++i) world.renderer().render(world.data(), world.camera("ego"), size, size, rgb);
    report << "| render ego " << size << "x" << size << " (" << render_platform() << ") | "
           << 1e3 * seconds_since(start) / o.render_frames << " ms/frame |\n";
  }
  // Collection: recorded episodes per minute (default recording: images, wrist, 64 tracks).
  struct Demo { const char* embodiment; const char* style; const char* scenes; };
  const Demo demos[] = {{"robot", "default", "lab"}, {"human", "default", "wild"}, {"human", "unaligned", "wild"}};
  for (const Demo& d : demos) {
    if (std::string(d.style) != "default") continue;
    RecordOptions record;
    record.image_size = o.image_size;
    const auto start = std::chrono::steady_clock::now();
    int64_t frames = 0;
    for (int i = 0; i < o.collect_episodes; ++i) {
      EpisodeSpec spec;
      spec.embodiment = d.embodiment;
      spec.scenes = d.scenes;
      spec.seed = 100 + i;
      spec.image_max = std::max(64, o.image_size);
      frames += record_demonstration(spec, record).episode.length();
    }
    const double s = seconds_since(start);
    report << "| collect " << d.embodiment << " (" << o.image_size << "px, tracks 64) | "
           << 60.0 * o.collect_episodes / s << " episodes/min (" << frames / s << " frames/s) |\n";
  }
  // Success rates: demonstrations without rendering over many seeds, per task.
  for (const std::string& task : task_names())
  for (const Demo& d : demos) {
    RecordOptions record;
    record.images = false;
    record.tracks.num_points = 0;
    int ok = 0;
    Progress progress("bench sim " + task + " " + d.embodiment + "/" + d.style, o.success_seeds, "ep");
    for (int i = 0; i < o.success_seeds; ++i) {
      EpisodeSpec spec;
      spec.task = task;
      spec.embodiment = d.embodiment;
      spec.style = d.style;
      spec.scenes = d.scenes;
      spec.seed = 10000 + i;
      ok += record_demonstration(spec, record).success;
      progress.tick(1, "ok " + std::to_string(ok));
    }
    report << "| success " << task << " " << d.embodiment << "/" << d.style << " (" << d.scenes << ") | " << ok << "/"
           << o.success_seeds << " = " << 100.0 * ok / o.success_seeds << " % |\n";
  }
  // Reachability: how many right-hand poses of each human style the robot's right arm can
  // take as end-effector targets (IK within 5 mm and 2 degrees).
  for (const Demo& d : demos) {
    if (std::string(d.embodiment) != "human") continue;
    RecordOptions record;
    record.images = false;
    record.tracks.num_points = 0;
    Eigen::Matrix4d base = Eigen::Matrix4d::Identity();
    base(1, 3) = -kArmBaseY;
    base(2, 3) = kArmBaseZ;
    const Arx5Kinematics arm(base);
    int reachable = 0, total = 0;
    for (int i = 0; i < 3; ++i) {
      EpisodeSpec spec;
      spec.embodiment = "human";
      spec.style = d.style;
      spec.seed = 300 + i;
      const Episode ep = record_demonstration(spec, record).episode;
      for (const Eigen::Matrix4d& T : ep.T_world_ee_right) {
        const IkResult r = arm.ik_with_restarts(T, (Vector6d() << 0, 1.2, 1.2, 0, 0, 0).finished());
        reachable += r.position_error_m < 5e-3 && r.rotation_error_rad < 2.0 * M_PI / 180.0;
        ++total;
      }
    }
    report << "| human/" << d.style << " right-hand poses reachable as robot EE targets | " << reachable << "/"
           << total << " = " << 100.0 * reachable / std::max(1, total) << " % |\n";
  }
  return report.str();
}

}  // namespace egowam::sim
