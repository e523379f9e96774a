#include "egowam/data/stats.h"

#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/io/episode_store.h"

namespace egowam::data {

StatsOptions StatsOptions::from_config(const Config& config) {
  StatsOptions options;
  options.q_low = config.get<double>("data.stats.q_low", options.q_low);
  options.q_high = config.get<double>("data.stats.q_high", options.q_high);
  options.quantiles.bins = config.get<int>("data.stats.bins", options.quantiles.bins);
  options.quantiles.buffer_values = config.get<int64_t>("data.stats.buffer_values", options.quantiles.buffer_values);
  options.clip = config.get<double>("data.stats.clip", options.clip);
  options.floor_position_m = config.get<double>("data.stats.floor.position", options.floor_position_m);
  options.floor_rotation = config.get<double>("data.stats.floor.rotation", options.floor_rotation);
  options.floor_gripper = config.get<double>("data.stats.floor.gripper", options.floor_gripper);
  if (!(options.q_low >= 0 && options.q_low < options.q_high && options.q_high <= 1)) {
    fail(config.source(), ": data.stats.q_low = ", options.q_low, ", data.stats.q_high = ", options.q_high,
         ": need 0 <= q_low < q_high <= 1");
  }
  if (!(options.clip >= 0) || !std::isfinite(options.clip))
    fail(config.source(), ": data.stats.clip = ", options.clip, " must be a finite value >= 0 (0: no clipping)");
  const std::pair<const char*, double> floors[] = {{"position", options.floor_position_m},
                                                   {"rotation", options.floor_rotation},
                                                   {"gripper", options.floor_gripper}};
  for (const auto& [kind, value] : floors) {
    if (!(value >= 0) || !std::isfinite(value))
      fail(config.source(), ": data.stats.floor.", kind, " = ", value, " must be a finite value >= 0");
  }
  return options;
}

std::vector<double> StatsOptions::floors(RotationRep rep) const {
  std::vector<double> out;
  for (int arm = 0; arm < 2; ++arm) {
    out.insert(out.end(), 3, floor_position_m);
    out.insert(out.end(), rotation_dims(rep), floor_rotation);
    out.push_back(floor_gripper);
  }
  return out;
}

NormalizerStats compute_stats(const std::vector<EpisodeSource>& episodes, const std::map<std::string, ChunkSpec>& specs,
                              const StatsOptions& options, const std::string& dataset) {
  NormalizerStats stats;
  for (const auto& [embodiment, spec] : specs) {
    std::vector<const EpisodeSource*> mine;
    for (const auto& episode : episodes) {
      if (episode.embodiment == embodiment) mine.push_back(&episode);
    }
    if (mine.empty()) fail(dataset, ": no episodes of embodiment '", embodiment, "', which the config names");

    // One estimator per arm and quantity: a chunk counts for an arm only where that arm is
    // tracked over the whole chunk (arm_tracked_over_chunk), as the loader masks its loss; an
    // arm never tracked has no rows and its dimensions are degenerate (normalised to 0).
    const int D = spec.dims(), H = D / 2;
    std::vector<ExactQuantiles> action, proprio;
    for (int arm = 0; arm < 2; ++arm) {
      action.emplace_back(H, std::vector<double>{options.q_low, options.q_high}, options.quantiles);
      proprio.emplace_back(H, std::vector<double>{options.q_low, options.q_high}, options.quantiles);
    }
    bool empty_arm[2] = {false, false};
    int64_t rows_pass[2] = {0, 0}, frames_seen = 0, chunks_masked[2] = {0, 0};
    std::vector<float> chunk(static_cast<size_t>(spec.k) * D);  // [k, D]
    std::vector<float> state(D);                                 // [D]
    std::vector<float> half(static_cast<size_t>(spec.k) * H);   // [k, D/2]
    auto all_done = [&] {
      for (int arm = 0; arm < 2; ++arm)
        if (!empty_arm[arm] && (!action[arm].done() || !proprio[arm].done())) return false;
      return true;
    };
    int pass = 0;
    while (!all_done()) {
      ++pass;
      Progress progress("stats " + embodiment + " pass " + std::to_string(pass), mine.size(), "episodes");
      rows_pass[0] = rows_pass[1] = 0;
      for (const EpisodeSource* source : mine) {
        const Episode episode = source->load();
        const EpisodePoses poses(episode, source->name);
        const int64_t frames = poses.num_valid_frames(spec);
        if (pass == 1) frames_seen += frames;
        for (int64_t t = 0; t < frames; ++t) {
          poses.action_chunk(t, spec, chunk.data());
          poses.proprio(t, spec.rotation, state.data());
          for (int arm = 0; arm < 2; ++arm) {
            if (empty_arm[arm]) continue;
            if (!arm_tracked_over_chunk(episode.tracked, episode.t_ns, t, spec.horizon_ns(), arm)) {
              if (pass == 1) ++chunks_masked[arm];
              continue;
            }
            ++rows_pass[arm];
            if (!action[arm].done()) {
              for (int i = 0; i < spec.k; ++i)
                std::copy_n(&chunk[static_cast<size_t>(i * D + arm * H)], H, &half[static_cast<size_t>(i * H)]);
              action[arm].add(half.data(), spec.k);
            }
            if (!proprio[arm].done()) proprio[arm].add(&state[static_cast<size_t>(arm * H)], 1);
          }
        }
        progress.tick();
      }
      for (int arm = 0; arm < 2; ++arm) {
        if (empty_arm[arm]) continue;
        if (pass == 1 && rows_pass[arm] == 0) {
          empty_arm[arm] = true;
          log_warn("stats ", embodiment, ": the ", arm == 0 ? "left" : "right",
                   " arm is not tracked over any chunk; its dimensions are degenerate (normalised to 0)");
          continue;
        }
        if (!action[arm].done()) action[arm].finish_pass();
        if (!proprio[arm].done()) proprio[arm].finish_pass();
      }
    }
    for (int arm = 0; arm < 2; ++arm)
      if (chunks_masked[arm] > 0)
        log_info("stats ", embodiment, ": ", chunks_masked[arm], " of ", frames_seen, " chunks left out of the ",
                 arm == 0 ? "left" : "right", " arm (not tracked over the chunk)");
    log_info("stats ", embodiment, ": ", mine.size(), " episodes, ", frames_seen, " frames, ", pass, " passes");
    for (const char* name : {"action", "proprio"}) {
      std::vector<ExactQuantiles>& estimators = std::string(name) == "action" ? action : proprio;
      QuantileRange range;
      range.q01.assign(static_cast<size_t>(D), 0.0);
      range.q99.assign(static_cast<size_t>(D), 0.0);
      for (int arm = 0; arm < 2; ++arm) {
        if (empty_arm[arm]) continue;
        const std::vector<double> lo = estimators[arm].quantile(0), hi = estimators[arm].quantile(1);
        std::copy(lo.begin(), lo.end(), range.q01.begin() + arm * H);
        std::copy(hi.begin(), hi.end(), range.q99.begin() + arm * H);
        range.count = std::max(range.count, estimators[arm].count());
      }
      range.mark_degenerate(options.floors(spec.rotation));
      range.clip = options.clip;
      const auto degenerate = range.degenerate_dims();
      if (!degenerate.empty()) {
        const auto names = step_dim_names(spec.rotation);
        std::string list;
        for (int64_t d : degenerate) list += (list.empty() ? "" : ", ") + names[static_cast<size_t>(d)];
        log_info("stats ", embodiment, ": ", name, " dims below their range floor, normalised to 0: ", list);
      }
      stats.ranges[embodiment][name] = std::move(range);
    }
    stats.attributes["horizon_s." + embodiment] = std::to_string(spec.horizon_s);
    stats.attributes["rotation"] = to_string(spec.rotation);
    stats.attributes["chunk_k"] = std::to_string(spec.k);
  }
  stats.attributes["dataset"] = dataset;
  stats.attributes["q_low"] = std::to_string(options.q_low);
  stats.attributes["q_high"] = std::to_string(options.q_high);
  stats.attributes["clip"] = std::to_string(options.clip);
  stats.attributes["floor.position"] = std::to_string(options.floor_position_m);
  stats.attributes["floor.rotation"] = std::to_string(options.floor_rotation);
  stats.attributes["floor.gripper"] = std::to_string(options.floor_gripper);
  return stats;
}

std::vector<EpisodeSource> episode_sources(const io::Dataset& dataset) {
  std::vector<EpisodeSource> sources;
  for (const io::EpisodeEntry& entry : dataset.episodes()) {
    const std::string path = entry.path;
    sources.push_back({path, entry.embodiment, [path] {
                         io::ReadOptions options;
                         options.images = false;
                         options.tracks = false;
                         return io::read_episode(path, options);
                       }});
  }
  return sources;
}

NormalizerStats compute_dataset_stats(const io::Dataset& dataset, const Config& config) {
  const auto specs = chunk_specs_for(config, dataset.embodiments());
  for (const auto& [embodiment, spec] : specs) {
    if (dataset.count_of(embodiment) == 0) {
      std::string present;
      for (const auto& name : dataset.embodiments()) present += (present.empty() ? "" : ", ") + name;
      fail(dataset.description(), ": no episodes of embodiment '", embodiment,
           "', which the config names in data.embodiments; present: ",
           present.empty() ? "none" : present);
    }
  }
  return compute_stats(episode_sources(dataset), specs, StatsOptions::from_config(config), dataset.description());
}

NormalizerStats run_stats(const std::string& dir, const Config& config) {
  const io::Dataset dataset = io::Dataset::open(dir);
  const NormalizerStats stats = compute_dataset_stats(dataset, config);
  stats.save(fs::join(dir, "stats.json"));
  config.save(fs::join(dir, "stats.config.yaml"));
  return stats;
}

std::map<std::string, ChunkSpec> chunk_specs_for(const Config& config, const std::vector<std::string>& present) {
  std::vector<std::string> names;
  if (config.has("data.embodiments")) {
    names = config.get<std::vector<std::string>>("data.embodiments");
  } else {
    names = present;
  }
  std::map<std::string, ChunkSpec> specs;
  for (const auto& name : names) specs[name] = ChunkSpec::from_config(config, name);
  return specs;
}

std::vector<std::string> step_dim_names(RotationRep rep) {
  std::vector<std::string> names;
  for (const char* arm : {"left", "right"}) {
    for (const char* c : {"x", "y", "z"}) names.push_back(std::string(arm) + "." + c);
    if (rep == RotationRep::kYpr) {
      for (const char* c : {"yaw", "pitch", "roll"}) names.push_back(std::string(arm) + "." + c);
    } else {
      for (int c = 0; c < 6; ++c) names.push_back(std::string(arm) + ".r6d" + std::to_string(c));
    }
    names.push_back(std::string(arm) + ".gripper");
  }
  return names;
}

std::string format_stats_table(const NormalizerStats& stats) {
  std::ostringstream out;
  char line[160];
  for (const auto& [embodiment, quantities] : stats.ranges) {
    const auto action = quantities.find("action");
    const auto proprio = quantities.find("proprio");
    const int64_t D = action != quantities.end() ? action->second.dims() : 0;
    const RotationRep rep = D == step_dims(RotationRep::kRot6d) ? RotationRep::kRot6d : RotationRep::kYpr;
    const auto names = step_dim_names(rep);
    out << embodiment;
    if (action != quantities.end()) out << "  (action rows " << action->second.count << ")";
    if (proprio != quantities.end()) out << "  (proprio rows " << proprio->second.count << ")";
    out << "\n";
    std::snprintf(line, sizeof(line), "  %-14s %12s %12s %12s %12s  %s\n", "dim", "action q01", "action q99",
                  "proprio q01", "proprio q99", "degenerate (range below floor -> 0)");
    out << line;
    for (int64_t d = 0; d < D; ++d) {
      const std::string name = d < static_cast<int64_t>(names.size()) ? names[d] : std::to_string(d);
      const double pq01 = proprio != quantities.end() && d < proprio->second.dims() ? proprio->second.q01[d] : NAN;
      const double pq99 = proprio != quantities.end() && d < proprio->second.dims() ? proprio->second.q99[d] : NAN;
      const bool pdeg = proprio != quantities.end() && d < proprio->second.dims() && proprio->second.is_degenerate(d);
      const bool adeg = action->second.is_degenerate(d);
      const char* mark = adeg && pdeg ? "action, proprio" : adeg ? "action" : pdeg ? "proprio" : "";
      std::snprintf(line, sizeof(line), "  %-14s %12.5f %12.5f %12.5f %12.5f  %s\n", name.c_str(), action->second.q01[d],
                    action->second.q99[d], pq01, pq99, mark);
      out << line;
    }
  }
  return out.str();
}

}  // namespace egowam::data
