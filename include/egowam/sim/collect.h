#pragma once
// Dataset collection: run a scripted demonstrator over many seeds, keep the successes as
// episode files (failures are counted, never written), and summarise.
#include <cstdint>
#include <string>

#include "egowam/sim/recorder.h"

namespace egowam::sim {

struct CollectOptions {
  std::string task = "cup-on-saucer";
  std::string embodiment = "robot";
  std::string style = "default";
  std::string scenes = "lab";
  /// Successful episodes to write.
  int episodes = 10;
  /// Output dataset folder (io/dataset.h: episodes/*.h5, manifest.json) plus collect.json.
  std::string out;
  /// Replace an existing dataset in `out`.
  bool overwrite = false;
  /// Base seed; attempt i uses seed + i.
  uint64_t seed = 0;
  /// Give up after this many attempts per requested episode. Default: 3.
  int max_attempts_per_episode = 3;
  /// Object placement range scale (EpisodeSpec::placement). Default: 1.
  double placement = 1.0;
  /// Demonstrations recorded at once, one thread each with its own simulator and renderer.
  /// The dataset does not depend on it (episodes are written in seed order). 0: every core.
  int workers = 0;
  RecordOptions record;
};

struct CollectSummary {
  int successes = 0;
  int failures = 0;
  double seconds = 0;
  double seconds_per_episode() const { return seconds / std::max(1, successes + failures); }
};

/// Largest --image-size: a 200-frame robot episode at this size holds ~1.9 GB of images.
inline constexpr int kMaxImageSize = 1024;

/// Throws egowam::Error naming the option and its value when one is out of range (unknown
/// task, embodiment, style or scenes; sizes, counts).
void check_collect_options(const CollectOptions& options);

/// Collects `options.episodes` successful demonstrations into `options.out`: the successes
/// among seeds seed, seed + 1, ... in seed order. Every option is checked first; with
/// `overwrite` an existing dataset is replaced only when the new one is complete, so a
/// failed collection leaves it as it was.
CollectSummary collect(const CollectOptions& options);

}  // namespace egowam::sim
