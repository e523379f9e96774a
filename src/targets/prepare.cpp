#include "egowam/targets/cache.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/io/dataset.h"
#include "egowam/io/episode_store.h"
#include "egowam/io/temporaries.h"
#include "egowam/targets/target_kind.h"

namespace egowam::targets {

void target_timesteps(const std::vector<int64_t>& t_ns, double horizon_s, std::vector<int64_t>* t,
                      std::vector<int64_t>* t_future) {
  t->clear();
  t_future->clear();
  if (t_ns.empty()) return;
  const int64_t horizon_ns = static_cast<int64_t>(std::llround(horizon_s * 1e9));
  for (size_t i = 0; i < t_ns.size(); ++i) {
    const int64_t goal = t_ns[i] + horizon_ns;
    if (goal > t_ns.back()) break;
    // Nearest frame to t + horizon.
    size_t j = static_cast<size_t>(std::lower_bound(t_ns.begin(), t_ns.end(), goal) - t_ns.begin());
    if (j > 0 && (j == t_ns.size() || goal - t_ns[j - 1] < t_ns[j] - goal)) --j;
    t->push_back(static_cast<int64_t>(i));
    t_future->push_back(static_cast<int64_t>(std::max(j, i)));
  }
}

PrepareReport prepare_targets(const Config& config, const std::string& dataset_dir,
                              const std::vector<std::string>& kinds, bool force) {
  const auto start = std::chrono::steady_clock::now();
  io::Dataset dataset = io::Dataset::open(dataset_dir);
  PrepareReport report;
  fs::ensure_dir(fs::join(dataset_dir, "targets"));
  // Cache files a killed prepare left half-written (io/temporaries.h).
  io::remove_stale_temporaries(fs::join(dataset_dir, "targets"));
  for (const std::string& kind : kinds) io::remove_stale_temporaries(fs::join(fs::join(dataset_dir, "targets"), kind));
  config.save(fs::join(fs::join(dataset_dir, "targets"), "config.yaml"));
  for (const std::string& kind : kinds) {
    auto computer = make_target_computer(kind, config);
    Progress progress("prepare " + kind, dataset.size(), "episode");
    for (const auto& entry : dataset.episodes()) {
      const std::string path = cache_path(dataset_dir, kind, entry.file);
      const std::string version = computer->version(entry.embodiment);
      const std::string existing = read_cache_version(path);
      if (!force && existing == version) {
        ++report.skipped;
        progress.tick(1, "skipped " + std::to_string(report.skipped));
        continue;
      }
      if (!existing.empty() && existing != version) {
        ++report.stale;
        log_info(path, ": stale cache (was ", existing, ", now ", version, "): rebuilding");
      }
      io::ReadOptions read;
      read.images = target_kind(kind).needs_images;
      Episode episode = io::read_episode(entry.path, read);
      EpisodeTargets targets = computer->compute(episode, entry.path);
      write_target_cache(path, targets, version);
      ++report.computed;
      report.timesteps += static_cast<int64_t>(targets.t.size());
      progress.tick(1, std::to_string(report.timesteps) + " timesteps");
    }
    progress.finish();
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  log_info("prepare: ", report.computed, " computed, ", report.skipped, " up to date, ", report.stale,
           " stale rebuilt, ", report.timesteps, " timesteps in ", format_duration(report.seconds));
  return report;
}

std::map<std::string, double> bench_targets(const Config& config, const std::string& dataset_dir,
                                            const std::vector<std::string>& kinds, int max_episodes) {
  io::Dataset dataset = io::Dataset::open(dataset_dir);
  std::map<std::string, double> rates;
  for (const std::string& kind : kinds) {
    auto computer = make_target_computer(kind, config);
    int64_t targets = 0;
    double seconds = 0;
    int n = 0;
    for (const auto& entry : dataset.episodes()) {
      if (n++ >= max_episodes) break;
      io::ReadOptions read;
      read.images = target_kind(kind).needs_images;
      Episode episode = io::read_episode(entry.path, read);
      const auto start = std::chrono::steady_clock::now();
      EpisodeTargets out = computer->compute(episode, entry.path);
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      targets += static_cast<int64_t>(out.t.size());
    }
    rates[kind] = seconds > 0 ? static_cast<double>(targets) / seconds : 0.0;
    std::printf("targets/%s: %lld targets in %.3f s = %.1f targets/s\n", kind.c_str(),
                static_cast<long long>(targets), seconds, rates[kind]);
  }
  return rates;
}

}  // namespace egowam::targets
