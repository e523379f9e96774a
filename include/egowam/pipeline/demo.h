#pragma once
// `egowam demo`, the project's main job for now (scripts/run.sh): writes a small SYNTHETIC
// robot + human dataset (data/synthetic.h, not the simulator), summarises it, computes the
// quantile normaliser (stats.json) and saves the resolved config beside its outputs.
#include <cstdint>
#include <ostream>
#include <string>

namespace egowam {
class Config;
}

namespace egowam::pipeline {

/// What run_demo() wrote.
struct DemoResult {
  std::string out_dir;      // demo.out
  std::string dataset_dir;  // <out>/dataset (manifest.json, episodes/, stats.json)
  std::string config_path;  // <out>/config.yaml, the resolved config
  std::string summary_path; // <out>/inspect.txt
  int64_t episodes = 0;
  int64_t frames = 0;
};

/// Runs the demo from a resolved config (keys demo.out, demo.episodes.{robot,human}, seed,
/// synthetic.*, data.*), printing the summaries to `out`.
DemoResult run_demo(const Config& config, std::ostream& out);

}  // namespace egowam::pipeline
