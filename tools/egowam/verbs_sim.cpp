// Verbs of the sim area: collect demonstrations, replay episodes, benchmark the simulator.
#include <iostream>
#include <limits>

#include "egowam/sim/bench.h"
#include "egowam/sim/collect.h"
#include "egowam/sim/replay.h"
#include "verbs.h"

namespace egowam::cli {
namespace {

constexpr int kIntMax = std::numeric_limits<int>::max();
// A seed: digits only (a uint64 option would take "-1" as 2^64 - 1).
const CLI::Validator kSeed(
    [](std::string& value) {
      return !value.empty() && value.find_first_not_of("0123456789") == std::string::npos
                 ? std::string()
                 : "expected a non-negative integer, got '" + value + "'";
    },
    "");

VerbRegistrar collect_verb("collect", "record scripted demonstrations in the simulator into a dataset",
                           [](CLI::App& app) {
  auto o = std::make_shared<sim::CollectOptions>();
  app.add_option("--task", o->task, "task name (cup-on-saucer, bag-grocery)")->capture_default_str();
  app.add_option("--embodiment", o->embodiment, "robot | human")->capture_default_str();
  app.add_option("--style", o->style, "demonstrator style: default | unaligned | steady (human)")->capture_default_str();
  app.add_option("--scenes", o->scenes, "scene distribution: lab | wild")->capture_default_str();
  app.add_option("--episodes", o->episodes, "successful episodes to write")
      ->check(CLI::Range(1, kIntMax))
      ->capture_default_str();
  app.add_option("--out", o->out, "output dataset folder")->required();
  app.add_option("--seed", o->seed, "base seed (attempt i uses seed + i)")
      ->check(kSeed)
      ->capture_default_str();
  app.add_option("--image-size", o->record.image_size, "ego and wrist image size (square)")
      ->check(CLI::Range(1, sim::kMaxImageSize))
      ->capture_default_str();
  app.add_option("--placement", o->placement, "object placement range scale about its centre (0..1)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--tracks", o->record.tracks.num_points, "ground-truth track points (0: none)")
      ->check(CLI::Range(0, kIntMax))
      ->capture_default_str();
  app.add_option("--track-query-every", o->record.tracks.query_every, "frames between track query frames")
      ->check(CLI::Range(1, kIntMax))
      ->capture_default_str();
  app.add_flag("--depth", o->record.depth, "also record ego depth");
  app.add_option("--workers", o->workers, "demonstrations recorded at once (0: every core); the dataset does not depend on it")
      ->check(CLI::Range(0, kIntMax))
      ->capture_default_str();
  app.add_flag("--overwrite", o->overwrite, "replace an existing dataset in --out");
  app.callback([o] { sim::collect(*o); });
});

VerbRegistrar replay_verb("replay", "write a video of an episode: ego view with tracks, wrist views",
                          [](CLI::App& app) {
  auto episode = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto o = std::make_shared<sim::ReplayOptions>();
  app.add_option("episode", *episode, "episode .h5 file")->required();
  app.add_option("--out", *out, "video path (.mp4 or .avi; default: beside the episode)");
  app.add_option("--view-size", o->view_size, "displayed height of each view")->capture_default_str();
  app.callback([=] { std::cout << sim::replay_episode(*episode, *out, *o) << "\n"; });
});

BenchRegistrar sim_bench("sim", "simulator: physics steps/s, render ms/frame, episodes/min, demonstrator success",
                         [](CLI::App& app) {
  auto o = std::make_shared<sim::SimBenchOptions>();
  app.add_option("--image-size", o->image_size, "image size for render/collect figures")->capture_default_str();
  app.add_option("--render-frames", o->render_frames, "frames per render measurement")->capture_default_str();
  app.add_option("--collect-episodes", o->collect_episodes, "episodes per embodiment for the collection rate")
      ->capture_default_str();
  app.add_option("--success-seeds", o->success_seeds, "seeds per demonstrator for success rates")
      ->capture_default_str();
  app.callback([o] { std::cout << sim::bench_sim(*o); });
});

}  // namespace
}  // namespace egowam::cli
