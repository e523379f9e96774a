#include "egowam/sim/collect.h"

#include <chrono>
#include <condition_variable>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <thread>
#include <vector>
#include <nlohmann/json.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/data/dataset.h"

namespace egowam::sim {

namespace {

// Demonstrations of attempts 0, 1, ... recorded by `workers` threads (none for one worker)
// and handed out in attempt order; at most 2 x workers finished ones wait in memory.
class OrderedResults {
 public:
  using Record = std::function<DemoResult(int)>;
  OrderedResults(Record record, int attempts, int workers) : record_(std::move(record)), attempts_(attempts) {
    if (workers > 1) {
      for (int i = 0; i < workers; ++i) threads_.emplace_back([this, workers] { work(2 * workers); });
    }
  }
  ~OrderedResults() { stop(); }

  // The result of `attempt`; attempts must be taken in order. Rethrows a worker's error.
  DemoResult take(int attempt) {
    if (threads_.empty()) return record_(attempt);
    std::unique_lock<std::mutex> lock(mutex_);
    done_cv_.wait(lock, [&] { return error_ || done_.count(attempt); });
    if (error_) std::rethrow_exception(error_);
    DemoResult r = std::move(done_[attempt]);
    done_.erase(attempt);
    taken_ = attempt + 1;
    room_cv_.notify_all();
    return r;
  }

  // Stops handing out attempts and joins the workers (their last demonstrations finish).
  void stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopped_ = true;
    }
    room_cv_.notify_all();
    for (auto& t : threads_) t.join();
    threads_.clear();
  }

 private:
  void work(int window) {
    for (;;) {
      int attempt;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        room_cv_.wait(lock, [&] { return stopped_ || next_ - taken_ < window; });
        if (stopped_ || error_ || next_ >= attempts_) return;
        attempt = next_++;
      }
      try {
        DemoResult r = record_(attempt);
        std::lock_guard<std::mutex> lock(mutex_);
        done_.emplace(attempt, std::move(r));
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!error_) error_ = std::current_exception();
      }
      done_cv_.notify_all();
    }
  }

  Record record_;
  const int attempts_;
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable done_cv_, room_cv_;
  std::map<int, DemoResult> done_;
  int next_ = 0, taken_ = 0;
  bool stopped_ = false;
  std::exception_ptr error_;
};

}  // namespace

CollectSummary collect(const CollectOptions& o) {
  check(!o.out.empty(), "sim: collect needs an output folder (--out)");
  check(o.episodes > 0, "sim: collect --episodes must be positive, got ", o.episodes);
  check(o.embodiment == "robot" || o.embodiment == "human", "sim: collect --embodiment must be robot or human, got '",
        o.embodiment, "'");
  make_task(o.task);  // validates the name before any work
  data::DatasetWriterOptions writer_options;
  writer_options.source = "sim";
  writer_options.overwrite = o.overwrite;
  data::DatasetWriter writer(o.out, writer_options);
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
  const int workers = o.workers > 0 ? o.workers : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  OrderedResults results(record, max_attempts, workers);
  for (int attempt = 0; attempt < max_attempts && summary.successes < o.episodes; ++attempt) {
    DemoResult result = results.take(attempt);
    // Failed demonstrations are counted and never written.
    if (!result.success) {
      ++summary.failures;
      log_debug("collect: seed ", o.seed + attempt, " failed at stage ", result.stage);
      progress.set_status("ok " + std::to_string(summary.successes) + " failed " + std::to_string(summary.failures));
      continue;
    }
    writer.add(result.episode, "train");
    ++summary.successes;
    progress.tick(1, "ok " + std::to_string(summary.successes) + " failed " + std::to_string(summary.failures));
  }
  results.stop();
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
