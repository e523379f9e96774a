#include "egowam/eval/rollout.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <atomic>
#include <chrono>
#include <mutex>
#include <iomanip>
#include <optional>
#include <random>
#include <sstream>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/data/action_chunk.h"
#include "egowam/model/checkpoint.h"
#include "egowam/policy/policy.h"
#include "egowam/serve/client.h"
#include "egowam/sim/env.h"
#include "egowam/sim/renderer.h"
#include "egowam/sim/replay.h"
#include "egowam/sim/simulation.h"
#include "egowam/sim/tasks/task.h"
#include "egowam/run/provenance.h"

namespace egowam::eval {
namespace {

// Ego | wrist left | wrist right, upscaled 4x, BGR for OpenCV.
cv::Mat video_frame(const sim::Observation& obs) {
  auto to_mat = [&](const std::vector<uint8_t>& rgb) {
    cv::Mat image(obs.height, obs.width, CV_8UC3, const_cast<uint8_t*>(rgb.data()));
    cv::Mat bgr;
    cv::cvtColor(image, bgr, cv::COLOR_RGB2BGR);
    cv::Mat big;
    cv::resize(bgr, big, cv::Size(obs.width * 4, obs.height * 4), 0, 0, cv::INTER_NEAREST);
    return big;
  };
  std::vector<cv::Mat> views{to_mat(obs.ego_rgb)};
  if (!obs.wrist_left_rgb.empty()) views.push_back(to_mat(obs.wrist_left_rgb));
  if (!obs.wrist_right_rgb.empty()) views.push_back(to_mat(obs.wrist_right_rgb));
  cv::Mat frame;
  cv::hconcat(views, frame);
  return frame;
}

class VideoFile {
 public:
  VideoFile(const std::string& path, double fps) : out_(path) { fps_ = fps; }
  void add(const cv::Mat& frame) {
    if (!writer_.isOpened()) {
      writer_.open(out_.tmp() + ".mp4", cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps_, frame.size());
      check(writer_.isOpened(), out_.final_path(), ": cannot open a video writer (OpenCV mp4v)");
    }
    writer_.write(frame);
    ++frames_;
  }
  void finish() {
    if (!writer_.isOpened()) return;
    writer_.release();
    const std::string video = out_.tmp() + ".mp4";
    try {
      sim::check_video_frames(video, frames_, out_.final_path());
    } catch (const Error&) {
      std::remove(video.c_str());
      throw;
    }
    std::rename(video.c_str(), out_.tmp().c_str());
    out_.commit();
  }
  ~VideoFile() {
    if (writer_.isOpened()) writer_.release();
    std::remove((out_.tmp() + ".mp4").c_str());  // an unfinished video (an error mid-episode)
  }

 private:
  fs::AtomicPath out_;
  cv::VideoWriter writer_;
  double fps_;
  int64_t frames_ = 0;
};

std::string results_csv(const EvalSummary& s) {
  std::ostringstream out;
  out << "seed,success,stage,score,duration_s,chunks,unstable\n";
  for (const auto& e : s.episodes) {
    out << e.seed << "," << (e.success ? 1 : 0) << "," << e.stage << "," << e.score << "," << e.duration_s << ","
        << e.chunks << "," << (e.unstable ? 1 : 0) << "\n";
  }
  return out.str();
}

nlohmann::json summary_json(const EvalSummary& s) {
  return {{"checkpoint", s.checkpoint},
          {"checkpoint_fingerprint", s.checkpoint_fingerprint},
          {"options", s.options},
          {"task", s.task},
          {"split", s.split},
          {"seeds", s.seeds},
          {"first_seed", s.episodes.empty() ? 0 : s.episodes.front().seed},
          {"weights", s.weights},
          {"episodes", s.episodes.size()},
          {"successes", s.successes},
          {"unstable_episodes", s.unstable},
          {"success_rate", s.success_rate},
          {"success_lower_uma95", s.uma_lower},
          {"uma_u", s.uma_u},
          {"success_lower_cp95", s.cp_lower},
          {"success_cp95", {s.cp_interval.lower, s.cp_interval.upper}},
          {"score_mean", s.score.mean},
          {"score_ci95", {s.score.interval.lower, s.score.interval.upper}},
          {"training_renderers", s.training_renderers},
          {"seconds", s.seconds}};
}

// The policy's proprio layout (data.rotation) from an observation's ego-frame poses.
std::vector<float> policy_proprio(const sim::Observation& obs, data::RotationRep rep) {
  if (rep == data::RotationRep::kYpr) {
    auto p = obs.proprio();
    return {p.begin(), p.end()};
  }
  data::ArmsTarget arms;
  arms.T_cam_ee_left = geo::SE3::from_matrix_unchecked(obs.T_cam_ee[0]);
  arms.T_cam_ee_right = geo::SE3::from_matrix_unchecked(obs.T_cam_ee[1]);
  arms.gripper_left = obs.gripper[0];
  arms.gripper_right = obs.gripper[1];
  std::vector<float> out(static_cast<size_t>(data::step_dims(rep)));
  data::encode_step(arms, rep, out.data());
  return out;
}

// A chunk in the policy's layout as the simulator's 14-D ypr steps.
std::vector<float> simulator_chunk(const policy::ActionChunk& chunk, data::RotationRep rep) {
  if (rep == data::RotationRep::kYpr) return chunk.values;
  std::vector<float> out;
  out.reserve(static_cast<size_t>(chunk.steps) * sim::kActionDims);
  for (int64_t i = 0; i < chunk.steps; ++i) {
    auto arms = data::decode_step(chunk.values.data() + i * chunk.dims, rep, "policy chunk step");
    auto step = sim::SimEnv::encode({arms.T_cam_ee_left.matrix(), arms.T_cam_ee_right.matrix()},
                                    {arms.gripper_left, arms.gripper_right});
    out.insert(out.end(), step.begin(), step.end());
  }
  return out;
}

// Where the rollouts get their chunks: the policy in this process, or `egowam serve`. Episodes
// run in lanes stepped together (EvalOptions::batch_episodes), each lane with its own noise.
class ChunkSource {
 public:
  virtual ~ChunkSource() = default;
  /// Restarts lane `lane`'s noise at `seed`.
  virtual void reseed(size_t lane, uint64_t seed) = 0;
  /// One chunk per lane in `lanes`, for the matching observation.
  virtual std::vector<policy::ActionChunk> act(const std::vector<size_t>& lanes,
                                               const std::vector<const policy::Observation*>& observations) = 0;
};

class LocalPolicy : public ChunkSource {
 public:
  LocalPolicy(policy::Policy policy, size_t lanes) : policy_(std::move(policy)), noise_(lanes) {}
  void reseed(size_t lane, uint64_t seed) override { noise_.at(lane).reseed(seed); }
  std::vector<policy::ActionChunk> act(const std::vector<size_t>& lanes,
                                       const std::vector<const policy::Observation*>& observations) override {
    std::vector<policy::NoiseStream*> streams;
    for (size_t lane : lanes) streams.push_back(&noise_.at(lane));
    return policy_.act_batch(observations, streams);  // one forward pass for every lane
  }

 private:
  policy::Policy policy_;
  std::vector<policy::NoiseStream> noise_;
};

// The server keeps one noise stream per connection, so one lane; a reseed travels with the
// next request.
class RemotePolicy : public ChunkSource {
 public:
  explicit RemotePolicy(serve::Client client) : client_(std::move(client)) {}
  void reseed(size_t, uint64_t seed) override { seed_ = seed; }
  std::vector<policy::ActionChunk> act(const std::vector<size_t>& lanes,
                                       const std::vector<const policy::Observation*>& observations) override {
    check(lanes.size() == 1, "eval: a server connection steps one episode at a time");
    return {client_.act(*observations.front(), std::exchange(seed_, std::nullopt))};
  }

 private:
  serve::Client client_;
  std::optional<uint64_t> seed_;
};

}  // namespace

std::string checkpoint_fingerprint(const std::string& checkpoint_dir) {
  return run::checkpoint_fingerprint(checkpoint_dir);
}

std::map<std::string, std::string> training_renderers(const Config& config) {
  std::map<std::string, std::string> out;
  for (const auto& [embodiment, dir] : run::training_datasets(config)) {
    const std::string settings = fs::join(dir, "collect.json");
    if (!fs::exists(settings)) continue;
    const auto j = nlohmann::json::parse(fs::read_text(settings), nullptr, false);
    if (j.is_object() && j.contains("renderer") && j["renderer"].is_string())
      out[embodiment + ": " + dir] = j["renderer"].get<std::string>();
  }
  return out;
}

namespace {

// Warns where the policy's training images came from another renderer than this evaluation's.
void warn_of_other_renderers(const std::string& checkpoint, const std::map<std::string, std::string>& trained) {
  const std::string now = sim::render_platform();
  for (const auto& [dataset, renderer] : trained) {
    if (renderer == now) continue;
    log_warn("eval: ", checkpoint, " trained on images drawn by '", renderer, "' (", dataset,
             "); this evaluation draws them with '", now, "': the policy sees another renderer's images");
  }
}

}  // namespace

nlohmann::json options_record(const EvalOptions& o) {
  nlohmann::json j = {{"task", o.task},           {"split", o.split},         {"episodes", o.episodes},
                      {"first_seed", o.first_seed}, {"execute_s", o.execute_s}, {"image_size", o.image_size},
                      {"max_duration_s", o.max_duration_s}, {"placement", o.placement}, {"policy_seed", o.policy_seed},
                      {"weights", o.weights},
                      // What draws the policy's images: another GL renderer is another input distribution.
                      {"renderer", sim::render_platform()}};
  if (o.blind) j["blind"] = true;  // recorded only when on: a sighted record is what it always was
  // Batched chunks round otherwise than one-by-one ones: recorded where more than one (a record
  // without it is one-by-one, as every evaluation was before).
  if (o.batch_episodes != 1) j["batch_episodes"] = o.batch_episodes;
  return j;
}


EvalSummary summarise(std::vector<EpisodeResult> episodes, uint64_t bound_seed) {
  check(!episodes.empty(), "evaluation: no episodes to summarise");
  EvalSummary s;
  s.episodes = std::move(episodes);
  std::vector<double> scores;
  for (const auto& e : s.episodes) {
    s.successes += e.success;
    s.unstable += e.unstable;
    scores.push_back(e.score);
  }
  const int64_t n = static_cast<int64_t>(s.episodes.size());
  s.success_rate = double(s.successes) / double(n);
  std::mt19937_64 rng(derive_seed(bound_seed, "uma"));
  s.uma_u = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
  s.uma_lower = uma_lower(s.successes, n, s.uma_u);
  s.cp_lower = clopper_pearson_lower(s.successes, n);
  s.cp_interval = clopper_pearson_interval(s.successes, n);
  s.score = mean_interval(scores);
  return s;
}

std::string format_summary(const EvalSummary& s) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(3) << s.task << "/" << s.split << ": success " << s.successes << "/"
      << s.episodes.size() << " = " << s.success_rate << " (95% lower: UMA " << s.uma_lower << " [u=" << s.uma_u
      << "], CP " << s.cp_lower << "; CP 95% [" << s.cp_interval.lower << ", " << s.cp_interval.upper
      << "]), score " << s.score.mean << " [" << s.score.interval.lower << ", " << s.score.interval.upper << "]"
      << " (seeds " << (s.seeds.empty() ? "fixed" : s.seeds) << ")";
  if (s.unstable > 0) out << "; " << s.unstable << " episode(s) ended by unstable physics, counted as failures";
  return out.str();
}

EvalSummary evaluate(const std::string& checkpoint_dir, const EvalOptions& options, const std::string& out_dir) {
  check(options.episodes > 0, "eval: --episodes must be positive, got ", options.episodes);
  check(sim::is_split(options.split), "eval: --split must be ", sim::kSplitNames, ", got '", options.split, "'");
  check(options.workers >= 0, "eval: --workers must be 0 (every core) or more, got ", options.workers);
  check(options.batch_episodes >= 1, "eval: --batch-episodes must be 1 or more, got ", options.batch_episodes);
  check(options.server.empty() || options.batch_episodes == 1, "eval: --batch-episodes ", options.batch_episodes,
        " needs the policy in this process; a server (", options.server, ") steps one episode at a time");
  auto start = std::chrono::steady_clock::now();
  std::vector<uint64_t> seeds;
  if (options.first_seed >= 0) {
    for (int i = 0; i < options.episodes; ++i) seeds.push_back(static_cast<uint64_t>(options.first_seed) + i);
  } else {
    seeds = sim::split_seeds(options.split, options.episodes);
  }
  // Episodes run on `workers` threads, each with its own policy (or server connection), an equal
  // share of the intra-op threads, and `batch_episodes` simulators stepped in lockstep: one
  // batched policy call for all of them at every chunk boundary. Every episode restarts its
  // noise from its seed, so the results do not depend on the worker count; batched, the chunks
  // differ from batch-1 ones by kernel rounding only.
  const int process_threads = runtime_threads();
  const int workers = std::min(resolve_workers(options.workers), static_cast<int>(seeds.size()));
  const size_t lanes = static_cast<size_t>(options.batch_episodes);
  const int total_threads = options.threads > 0 ? options.threads : process_threads;
  const int worker_threads = workers > 1 ? std::max(1, total_threads / workers) : options.threads;

  // What the rollouts need to know about the policy: from the checkpoint, or the server's metadata.
  std::unique_ptr<ChunkSource> first_source;
  std::string checkpoint = checkpoint_dir, fingerprint, weights;
  std::map<std::string, std::string> trained_renderers;
  double horizon_s = 1.5;
  data::RotationRep rotation = data::RotationRep::kYpr;
  bool wrist = false;
  policy::PolicyOptions policy_options;
  policy_options.seed = options.policy_seed;
  policy_options.threads = worker_threads;
  policy_options.weights = options.weights;
  policy_options.device = options.device;
  if (options.server.empty()) {
    Config config = model::load_checkpoint_config(checkpoint_dir);
    trained_renderers = training_renderers(config);
    horizon_s = config.get<double>("data.horizon_s.robot", 1.5);
    // The simulator executes 14-D ypr steps; a rot6d policy's chunks are converted.
    rotation = data::rotation_rep_from_config(config);

    // The simulator renders at --image-size; a policy trained on other sizes would see
    // resampled images it never trained on.
    if (config.has("model.image_size")) {
      const auto trained = config.get<std::vector<int64_t>>("model.image_size");
      check(trained.size() == 2 && trained[0] == options.image_size && trained[1] == options.image_size,
            checkpoint_dir, ": trained on ",
            trained.size() == 2 ? std::to_string(trained[0]) + "x" + std::to_string(trained[1]) : "?",
            " images (model.image_size), --image-size is ", options.image_size, "; evaluate at the training size");
    }
    policy::Policy policy = policy::Policy::load(checkpoint_dir, policy_options);
    weights = policy.uses_ema() ? "ema" : "raw";
    fingerprint = checkpoint_fingerprint(checkpoint_dir);
    wrist = config.get<int>("model.embodiments.robot.wrist_cameras", 0) > 0;
    first_source = std::make_unique<LocalPolicy>(std::move(policy), lanes);
  } else {
    serve::Client client = serve::Client::connect(options.server, options.api_key);
    const serve::ModelSpec& spec = client.metadata();
    check(spec.image_height == options.image_size && spec.image_width == options.image_size, options.server,
          ": serves a model of ", spec.image_height, "x", spec.image_width, " images, --image-size is ",
          options.image_size, "; evaluate at the training size");
    const auto& robot = spec.embodiment("robot");
    horizon_s = robot.horizon_s;
    rotation = data::parse_rotation_rep(spec.rotation, options.server + ": metadata rotation");
    wrist = robot.wrist_cameras > 0;
    weights = spec.weights;
    check(options.weights == "auto" || options.weights == weights, options.server, ": serves the ", weights,
          " weights, --weights is ", options.weights, " (set it with egowam serve --weights)");
    fingerprint = spec.checkpoint_fingerprint;
    if (checkpoint.empty()) {
      checkpoint = spec.checkpoint;
    } else {
      check(checkpoint_fingerprint(checkpoint_dir) == fingerprint, options.server, ": serves ", spec.checkpoint,
            " (weights ", fingerprint, "), not ", checkpoint_dir);
    }
    const std::string served_config = fs::join(checkpoint, "config.yaml");
    if (fs::exists(served_config)) trained_renderers = training_renderers(Config::load(served_config));
    first_source = std::make_unique<RemotePolicy>(std::move(client));
  }
  // Another worker's policy: loaded (or connected) in that worker's thread, whose intra-op
  // thread setting it takes.
  auto make_source = [&]() -> std::unique_ptr<ChunkSource> {
    if (options.server.empty())
      return std::make_unique<LocalPolicy>(policy::Policy::load(checkpoint_dir, policy_options), lanes);
    return std::make_unique<RemotePolicy>(serve::Client::connect(options.server, options.api_key));
  };
  const double execute_s = options.execute_s > 0 ? options.execute_s : horizon_s / 2;
  warn_of_other_renderers(checkpoint, trained_renderers);

  sim::EnvOptions env_options;
  env_options.image_size = options.image_size;
  env_options.wrist = wrist;
  env_options.max_duration_s =
      options.max_duration_s > 0 ? options.max_duration_s : sim::make_task(options.task)->time_limit_s();
  env_options.placement = options.placement;

  if (!out_dir.empty()) fs::ensure_dir(fs::join(out_dir, "videos"));
  std::vector<EpisodeResult> results(seeds.size());
  Progress progress("eval " + options.task + "/" + options.split, options.episodes, "ep");
  std::mutex progress_mutex;
  int finished = 0, successes = 0;
  // One episode in one lane of a worker.
  struct Lane {
    std::unique_ptr<sim::SimEnv> env;
    bool active = false;
    size_t index = 0;  // in `seeds`
    EpisodeResult result;
    sim::Observation obs;
    std::unique_ptr<VideoFile> video;
  };
  // Blind: every camera black from the first frame on (the videos show what the policy saw).
  auto blank = [&](sim::Observation& o) {
    if (options.blind)
      for (auto* image : {&o.ego_rgb, &o.wrist_left_rgb, &o.wrist_right_rgb}) std::fill(image->begin(), image->end(), 0);
  };
  auto start_episode = [&](Lane& lane, size_t lane_id, ChunkSource& source, size_t index) {
    const uint64_t seed = seeds[index];
    lane.active = true;
    lane.index = index;
    lane.result = EpisodeResult{};
    lane.result.seed = seed;
    source.reseed(lane_id, derive_seed(options.policy_seed, "episode/" + std::to_string(seed)));
    lane.obs = lane.env->reset(options.task, options.split, seed);
    blank(lane.obs);
    lane.video.reset();
    if (!out_dir.empty() && static_cast<int>(index) < options.videos) {
      std::ostringstream name;
      name << "videos/" << options.split << "_seed" << seed << ".mp4";
      lane.video = std::make_unique<VideoFile>(fs::join(out_dir, name.str()), 1.0 / execute_s);
      lane.video->add(video_frame(lane.obs));
    }
  };
  auto finish_episode = [&](Lane& lane) {
    if (lane.video) lane.video->finish();
    lane.video.reset();
    const sim::SimEnv& env = *lane.env;
    EpisodeResult& r = lane.result;
    r.success = env.success();
    r.stage = env.stage();
    r.score = env.score();
    r.duration_s = lane.obs.t_s;
    r.unstable = env.unstable();
    if (r.unstable)
      log_warn("eval: ", options.split, " seed ", r.seed, ": the simulation went unstable after ", r.duration_s,
               " s (MuJoCo reset its state); the episode ends there, a failure at stage ", r.stage);
    results[lane.index] = r;
    lane.active = false;
    std::lock_guard<std::mutex> lock(progress_mutex);
    ++finished;
    successes += r.success;
    progress.tick(1, "success " + std::to_string(successes) + "/" + std::to_string(finished));
  };
  std::atomic<bool> failed{false};  // a worker threw: the others stop at their next chunk
  // Groups of `lanes` consecutive episodes, stepped in lockstep; the workers take whole groups.
  // Which episodes share a batch (and so every chunk's rounding) depends on batch_episodes
  // alone, not on the worker count.
  const size_t groups = (seeds.size() + lanes - 1) / lanes;
  std::atomic<size_t> next_group{0};
  auto run_worker = [&](ChunkSource& source) {
    std::vector<Lane> lane(std::min(lanes, seeds.size()));
    for (auto& l : lane) l.env = std::make_unique<sim::SimEnv>(env_options);
    std::vector<size_t> active;
    std::vector<policy::Observation> requests(lane.size());
    std::vector<const policy::Observation*> batch;
    for (size_t g = next_group++; g < groups && !failed; g = next_group++) {
      const size_t first = g * lanes, count = std::min(lanes, seeds.size() - first);
      for (size_t l = 0; l < count; ++l) start_episode(lane[l], l, source, first + l);
      while (!failed) {
        active.clear();
        batch.clear();
        for (size_t l = 0; l < count; ++l) {
          if (!lane[l].active) continue;
          if (lane[l].env->done()) {
            finish_episode(lane[l]);
            continue;
          }
          const sim::Observation& obs = lane[l].obs;
          policy::Observation& p = requests[l];
          p.embodiment = "robot";
          p.ego = {obs.ego_rgb.data(), obs.height, obs.width};
          p.wrist.clear();
          if (wrist)
            p.wrist = {{obs.wrist_left_rgb.data(), obs.height, obs.width}, {obs.wrist_right_rgb.data(), obs.height, obs.width}};
          p.proprio = policy_proprio(obs, rotation);
          active.push_back(l);
          batch.push_back(&p);
        }
        if (active.empty()) break;
        const std::vector<policy::ActionChunk> chunks = source.act(active, batch);
        for (size_t i = 0; i < active.size(); ++i) {
          Lane& l = lane[active[i]];
          l.obs = l.env->step(simulator_chunk(chunks[i], rotation), static_cast<int>(chunks[i].steps), horizon_s, execute_s);
          blank(l.obs);
          ++l.result.chunks;
          if (l.video) l.video->add(video_frame(l.obs));
        }
      }
    }
  };
  try {
    parallel_for(static_cast<size_t>(workers), workers, [&](size_t worker) {
      try {
        std::unique_ptr<ChunkSource> own = worker == 0 ? std::move(first_source) : make_source();
        run_worker(*own);
      } catch (...) {
        failed = true;
        throw;
      }
    });
  } catch (...) {
    if (workers > 1) configure_runtime(process_threads);
    throw;
  }
  if (workers > 1) configure_runtime(process_threads);  // worker 0 ran on this thread
  progress.finish();
  EvalSummary summary = summarise(results, options.bound_seed);
  summary.checkpoint = checkpoint;
  summary.checkpoint_fingerprint = fingerprint;
  summary.options = options_record(options);
  summary.task = options.task;
  summary.split = options.split;
  summary.seeds = options.first_seed >= 0 ? std::to_string(options.first_seed) + ":" + std::to_string(options.episodes)
                                          : "fixed";
  summary.weights = weights;
  summary.training_renderers = trained_renderers;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!out_dir.empty()) {
    fs::write_text_atomic(fs::join(out_dir, "episodes.csv"), results_csv(summary));
    fs::write_text_atomic(fs::join(out_dir, "summary.json"), summary_json(summary).dump(2) + "\n");
  }
  return summary;
}

}  // namespace egowam::eval
