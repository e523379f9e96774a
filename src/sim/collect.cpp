#include "egowam/sim/collect.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/core/prefetch.h"
#include "egowam/core/runtime.h"
#include "egowam/io/dataset.h"
#include "egowam/sim/renderer.h"

namespace egowam::sim {

void check_collect_options(const CollectOptions& o) {
  check(!o.out.empty(), "sim: collect needs an output folder (--out)");
  check(o.episodes > 0, "sim: collect --episodes must be positive, got ", o.episodes);
  check(o.embodiment == "robot" || o.embodiment == "human", "sim: collect --embodiment must be robot or human, got '",
        o.embodiment, "'");
  make_task(o.task);  // validates the name
  if (o.embodiment == "robot")
    check(o.style == "default", "sim: collect --style must be default for the robot, got '", o.style, "'");
  else
    check(o.style == "default" || o.style == "unaligned" || o.style == "steady",
          "sim: collect --style must be default, unaligned or steady for a human, got '", o.style, "'");
  check(o.scenes == "lab" || o.scenes == "wild", "sim: collect --scenes must be lab or wild, got '", o.scenes, "'");
  check(o.max_attempts_per_episode > 0, "sim: collect max_attempts_per_episode must be positive, got ",
        o.max_attempts_per_episode);
  check(o.placement >= 0 && o.placement <= 1, "sim: collect --placement must be in 0..1, got ", o.placement);
  check(o.workers >= 0, "sim: collect --workers must be 0 (every core) or more, got ", o.workers);
  const RecordOptions& r = o.record;
  check(r.image_size > 0 && r.image_size <= kMaxImageSize, "sim: collect --image-size must be 1..", kMaxImageSize,
        ", got ", r.image_size);
  check(r.fps > 0 && std::isfinite(r.fps), "sim: collect fps must be positive, got ", r.fps);
  check(r.settle_s >= 0 && std::isfinite(r.settle_s), "sim: collect settle_s must be >= 0, got ", r.settle_s);
  check(r.tracks.num_points >= 0, "sim: collect --tracks must be 0 (none) or more, got ", r.tracks.num_points);
  check(r.tracks.query_every > 0, "sim: collect --track-query-every must be positive, got ", r.tracks.query_every);
}

CollectSummary collect(const CollectOptions& o) {
  // Everything is checked before the output is touched; an existing dataset is replaced
  // only once the new one is complete (io::DatasetWriter).
  check_collect_options(o);
  io::DatasetWriterOptions writer_options;
  writer_options.source = "sim";
  writer_options.overwrite = o.overwrite;
  io::DatasetWriter writer(o.out, writer_options);
  CollectSummary summary;
  const auto start = std::chrono::steady_clock::now();
  Progress progress("collect " + o.task + "/" + o.embodiment, o.episodes, "ep");
  const int max_attempts = o.episodes * std::max(1, o.max_attempts_per_episode);
  auto record = [&o](int attempt) {
    EpisodeSpec spec;
    spec.task = o.task;
    spec.embodiment = o.embodiment;
    spec.style = o.style;
    spec.scenes = o.scenes;
    spec.seed = o.seed + static_cast<uint64_t>(attempt);
    spec.image_max = std::max(64, o.record.image_size);
    spec.placement = o.placement;
    return record_demonstration(spec, o.record);
  };
  const int workers = resolve_workers(o.workers);
  // Demonstrations recorded ahead on `workers` threads, taken in seed order; at most 2 x workers
  // finished ones wait in memory.
  OrderedPrefetcher<DemoResult> results(record, 0, workers, 2 * workers, max_attempts);
  for (int attempt = 0; attempt < max_attempts && summary.successes < o.episodes; ++attempt) {
    DemoResult result = results.next();
    // Failed demonstrations are counted and never written.
    if (!result.success) {
      ++summary.failures;
      log_debug("collect: seed ", o.seed + attempt, " failed at stage ", result.stage,
                result.unstable ? " (the simulation went unstable)" : "");
      progress.set_status("ok " + std::to_string(summary.successes) + " failed " + std::to_string(summary.failures));
      continue;
    }
    writer.add(result.episode, "train");
    ++summary.successes;
    progress.tick(1, "ok " + std::to_string(summary.successes) + " failed " + std::to_string(summary.failures));
  }
  progress.finish();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  check(summary.successes == o.episodes, "sim: collect wrote only ", summary.successes, " of ", o.episodes,
        " episodes to ", o.out, " after ", max_attempts, " attempts (", summary.failures, " failures); no manifest written");
  writer.finish();
  // The resolved collection settings travel beside the dataset.
  const nlohmann::json settings = {{"task", o.task},
                                   {"embodiment", o.embodiment},
                                   {"style", o.style},
                                   {"scenes", o.scenes},
                                   {"seed", o.seed},
                                   {"episodes", o.episodes},
                                   {"placement", o.placement},
                                   {"image_size", o.record.image_size},
                                   {"wrist", o.record.wrist},
                                   {"depth", o.record.depth},
                                   {"fps", o.record.fps},
                                   {"track_points", o.record.tracks.num_points},
                                   {"track_query_every", o.record.tracks.query_every},
                                   {"renderer", render_platform()},
                                   {"successes", summary.successes},
                                   {"failures", summary.failures},
                                   {"seconds", summary.seconds}};
  fs::write_text_atomic(fs::join(o.out, "collect.json"), settings.dump(2) + "\n");
  log_info("collect: ", summary.successes, " episodes written to ", o.out, ", ", summary.failures,
           " failed demonstrations discarded, ", summary.seconds_per_episode(), " s/episode (",
           format_duration(summary.seconds), " total)");
  return summary;
}

}  // namespace egowam::sim
