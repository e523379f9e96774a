#pragma once
// Policy evaluation in the simulator (paper Sec. 5): action-only rollouts of a checkpoint over
// the fixed seeds of a split, per-episode results, videos of the first episodes, and the
// success rate with its 95 % bounds (randomised UMA and Clopper-Pearson) and the mean
// normalised sub-task score with a 95 % interval. Torch-free header.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "egowam/eval/bounds.h"

namespace egowam {
class Config;
}

namespace egowam::eval {

/// `egowam eval`'s and the study's lockstep batch (EvalOptions::batch_episodes). One by one: on
/// this project's CPU machine a batch of 4 was only 1.06x faster (the policy is ~13 % of an
/// episode; bench/RESULTS.md), while its rounding changes 7 of 50 episodes' outcomes against
/// every one-by-one evaluation made so far.
constexpr int kDefaultBatchEpisodes = 1;

struct EvalOptions {
  std::string task = "cup-on-saucer";
  std::string split = "id";  ///< id | wild | ood | wide | calib (sim::split_episode)
  int episodes = 20;
  /// Episode seeds first_seed, first_seed + 1, ... (same scene and placement distributions as
  /// the split); < 0: the split's fixed list (sim::split_seeds), which studies report.
  int64_t first_seed = -1;
  /// Seconds of each predicted chunk executed before re-planning (receding horizon);
  /// <= 0: half the robot horizon.
  double execute_s = 0;
  /// Rollout videos for the first `videos` episodes (MP4, ego view | wrist views).
  int videos = 2;
  int image_size = 64;
  /// Episode time limit; <= 0: the task's default (sim::Task::time_limit_s()).
  double max_duration_s = 0;
  /// Object placement range scale of the split's episodes (sim EpisodeSpec::placement).
  double placement = 1.0;
  uint64_t policy_seed = 0;
  /// Every camera image black before the policy sees it (the videos too): how much the policy
  /// owes to vision (the study's blind baseline).
  bool blind = false;
  /// auto | raw | ema (policy::PolicyOptions::weights).
  std::string weights = "auto";
  /// The policy's device (policy::PolicyOptions::device): cpu | cuda | cuda:N. Not part of the
  /// recorded options: the noise is drawn on the CPU, so results differ only by rounding.
  std::string device = "cpu";
  /// Seed of the UMA bound's auxiliary uniform draw (reported with the bound).
  uint64_t bound_seed = 0;
  /// Intra-op threads in all (shared among the workers); 0: the process's setting.
  int threads = 0;
  /// Episodes run in parallel on this many threads, each with its own simulator and policy
  /// (0: every core). The results do not depend on it (each episode reseeds the policy).
  int workers = 1;
  /// Episodes each worker steps in lockstep, with one batched policy call for all of them at
  /// each chunk boundary (in process only: a server steps one at a time). 1: one by one, the
  /// results a function of the episode seeds alone; more: the chunks differ from one-by-one
  /// ones by batched kernels' rounding (<= 1e-5), which the closed loop amplifies, so the
  /// results are a function of the seeds and this (not of the worker count). Recorded when not 1.
  int batch_episodes = 1;
  /// ws://HOST:PORT of `egowam serve`: the rollouts query that server instead of loading the
  /// policy (the checkpoint folder may then be empty; the server's metadata says the model).
  /// The server's noise seed is restarted per episode as in process, so results are equal.
  std::string server;
  /// The server's api key (serve --api-key), if it has one.
  std::string api_key;
};

struct EpisodeResult {
  uint64_t seed = 0;
  bool success = false;
  int stage = 0;
  double score = 0;      ///< normalised sub-task score in [0, 1]
  double duration_s = 0;
  int chunks = 0;
  bool unstable = false;  ///< the physics went unstable and ended the episode (World::unstable)
};

struct EvalSummary {
  std::string checkpoint, task, split;
  /// Hash of the checkpoint's weights (run/identity.h) and the options it ran with:
  /// what the study compares before it reuses an evaluation.
  std::string checkpoint_fingerprint;
  nlohmann::json options;
  std::string seeds;    ///< "fixed" (the split's list) or "FIRST:COUNT"
  std::string weights;  ///< "ema" or "raw": the weights the policy ran with
  std::vector<EpisodeResult> episodes;
  int successes = 0;
  int unstable = 0;  ///< episodes the physics ended (failures)
  double success_rate = 0;
  double uma_lower = 0, uma_u = 0;  ///< one-sided 95 % lower bound and its uniform draw
  double cp_lower = 0;              ///< one-sided 95 % Clopper-Pearson lower bound
  Interval cp_interval;             ///< two-sided 95 % Clopper-Pearson interval
  MeanInterval score;               ///< mean normalised score, 95 % t-interval
  double seconds = 0;
  /// The GL renderers that drew the policy's training images (training_renderers), by
  /// "<embodiment>: <folder>"; empty where unknown (a server without a checkpoint folder).
  std::map<std::string, std::string> training_renderers;
};

/// Runs the rollouts; writes `out_dir`/episodes.csv, summary.json and videos/ when out_dir
/// is not empty (atomically per file). Shows progress. With options.server set and a
/// checkpoint folder given, the server must serve that checkpoint (same weights hash).
EvalSummary evaluate(const std::string& checkpoint_dir, const EvalOptions& options, const std::string& out_dir);

/// Summary statistics from per-episode results (exposed for the study and tests).
EvalSummary summarise(std::vector<EpisodeResult> episodes, uint64_t bound_seed);

/// The GL renderers that drew a run's training images: the "renderer" of the collect.json in
/// each train.data folder of its resolved `config`, by "<embodiment>: <folder>". Folders
/// without one (imported data, a collection older than the record, a folder moved away) are
/// left out. evaluate() warns where one differs from sim::render_platform(): the policy then
/// sees images from another renderer than it trained on.
std::map<std::string, std::string> training_renderers(const Config& config);

/// The weights hash an evaluation of `checkpoint_dir` records.
std::string checkpoint_fingerprint(const std::string& checkpoint_dir);
/// The options an evaluation records (everything that changes its result, the GL renderer that
/// draws its images among them: sim::render_platform()).
nlohmann::json options_record(const EvalOptions& options);

/// A one-line human-readable summary.
std::string format_summary(const EvalSummary& summary);

}  // namespace egowam::eval
