// Verbs of the io area: inspect (episode or dataset summary) and demo (the main job for now).
#include <iostream>

#include "egowam/core/config.h"
#include "egowam/pipeline/demo.h"
#include "egowam/data/episode_bench.h"
#include "egowam/io/inspect.h"
#include "verbs.h"

namespace egowam::cli {
namespace {

VerbRegistrar inspect_verb("inspect", "summarise an episode file (.h5) or a dataset folder (manifest.json)",
                           [](CLI::App& app) {
  auto path = std::make_shared<std::string>();
  auto options = std::make_shared<io::InspectOptions>();
  app.add_option("path", *path, "episode file or dataset folder")->required();
  app.add_option("--max-pose-episodes", options->max_pose_episodes,
                 "dataset: read poses of at most this many episodes per embodiment (0: none)");
  auto png = std::make_shared<std::string>();
  auto camera = std::make_shared<std::string>("ego");
  auto frame = std::make_shared<int64_t>(0);
  app.add_option("--png", *png, "episode: also write one frame as PNG to this file");
  app.add_option("--camera", *camera, "camera of --png");
  app.add_option("--frame", *frame, "frame index of --png");
  auto verify = std::make_shared<bool>(false);
  app.add_flag("--verify", *verify,
               "also read every image frame of every episode (the summary reads none): exit 1 naming "
               "the episodes that cannot be read");
  app.callback([=] {
    std::cout << io::inspect(*path, *options);
    if (!png->empty()) io::export_frame_png(*path, *camera, *frame, *png);
    if (*verify) std::cout << io::verify(*path);
  });
});

VerbRegistrar demo_verb("demo",
                        "write a small synthetic robot + human dataset (not the simulator), inspect it, "
                        "compute its normaliser; saves the resolved config beside its outputs",
                        [](CLI::App& app) {
  auto preset = std::make_shared<std::string>("smoke");
  auto out = std::make_shared<std::string>();
  auto episodes = std::make_shared<int>(0);
  auto overrides = std::make_shared<std::vector<std::string>>();
  app.add_option("--preset", *preset, "preset under configs/ or a YAML path");
  app.add_option("--out", *out, "output folder (default: demo.out of the config, runs/demo)");
  app.add_option("--episodes", *episodes, "episodes per embodiment (default: demo.episodes of the config, 4)");
  app.add_option("overrides", *overrides, "dotted overrides, key=value (e.g. synthetic.height=96)");
  app.callback([=] {
    Config config = Config::load(*preset);
    config.apply_overrides(*overrides);
    if (!out->empty()) config.set("demo.out", *out);
    if (*episodes != 0) {
      config.set("demo.episodes.robot", *episodes);
      config.set("demo.episodes.human", *episodes);
    }
    pipeline::run_demo(config, std::cout);
  });
});

BenchRegistrar io_bench("io", "episode store: write/read throughput, file size per deflate level, random frame reads",
                        [](CLI::App& app) {
  auto options = std::make_shared<data::EpisodeBenchOptions>();
  app.add_option("--dir", options->dir, "folder for the episode files (default: a temporary folder)");
  app.add_option("--episodes", options->episodes, "episodes per deflate level");
  app.add_option("--length", options->length, "frames per episode");
  app.add_option("--height", options->height, "image height");
  app.add_option("--width", options->width, "image width");
  app.add_option("--reads", options->random_reads, "random frame reads per level");
  app.add_option("--compression", options->compression, "deflate levels to compare");
  app.add_option("--seed", options->seed, "seed");
  app.callback([=] { std::cout << data::run_episode_bench(*options); });
});

}  // namespace
}  // namespace egowam::cli
