#include "egowam/train/loader.h"

#include <algorithm>
#include <cstring>
#include <random>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/io/episode_store.h"
#include "egowam/targets/cache.h"
#include "egowam/targets/target_kind.h"

#include <nlohmann/json.hpp>

namespace egowam::train {

std::map<std::string, std::vector<io::EpisodeEntry>> training_episodes(const Config& config) {
  check(config.has("train.data"), config.source(), ": missing config key 'train.data' (embodiment -> dataset dirs)");
  std::map<std::string, std::vector<io::EpisodeEntry>> out;
  for (const auto& item : config.root()["train"]["data"]) {
    std::string embodiment = item.first.as<std::string>();
    std::vector<std::string> dirs;
    if (item.second.IsSequence()) {
      dirs = item.second.as<std::vector<std::string>>();
    } else {
      dirs.push_back(item.second.as<std::string>());
    }
    io::Dataset dataset = io::Dataset::open(dirs);
    auto entries = dataset.episodes_of(embodiment, "train");
    check(!entries.empty(), dataset.description(), ": no 'train' episodes of embodiment '", embodiment,
          "' (train.data.", embodiment, ")");
    out[embodiment] = entries;
  }
  return out;
}

std::map<std::string, std::vector<io::EpisodeEntry>> validation_episodes(const Config& config) {
  std::map<std::string, std::vector<io::EpisodeEntry>> out;
  if (!config.has("train.val.data")) return out;
  for (const auto& item : config.root()["train"]["val"]["data"]) {
    const std::string embodiment = item.first.as<std::string>();
    const auto dirs = item.second.IsSequence() ? item.second.as<std::vector<std::string>>()
                                               : std::vector<std::string>{item.second.as<std::string>()};
    std::vector<io::EpisodeEntry> entries;
    try {
      entries = io::Dataset::open(dirs).episodes_of(embodiment);
    } catch (const Error& e) {
      fail(e.what(), " (train.val.data.", embodiment, ")");
    }
    check(!entries.empty(), "train.val.data.", embodiment, ": no episodes of embodiment '", embodiment, "'");
    out[embodiment] = entries;
  }
  return out;
}

// One episode held open for random access: its reader, validated poses, and tracks.
struct EmbodimentSource::Episode {
  io::EpisodeReader reader;
  data::EpisodePoses poses;
  std::unique_ptr<io::import::PointTracks> tracks;  // point-query kinds only; null when the episode has none
  std::unique_ptr<targets::EpisodeTargets> cached;  // cached kinds: the prepared cache
  std::map<int64_t, int64_t> cached_row;             // frame t -> row of the cache
  int64_t valid = 0;
  bool wrist = false;
  bool untracked = false;  // some frame has an untracked arm (io/episode.h `tracked`)

  Episode(const std::string& path, bool want_tracks)
      : reader(path, want_tracks), poses(reader.episode(), path) {}
};

EmbodimentSource::EmbodimentSource(std::string embodiment, std::vector<io::EpisodeEntry> entries,
                                   data::ChunkSpec spec, const data::NormalizerStats& stats,
                                   const LoaderOptions& options)
    : embodiment_(std::move(embodiment)),
      entries_(std::move(entries)),
      spec_(spec),
      action_range_(stats.at(embodiment_, "action")),
      proprio_range_(stats.at(embodiment_, "proprio")),
      options_(options) {
  check(!entries_.empty(), "loader: no episodes of embodiment '", embodiment_, "'");
  check(action_range_.dims() == spec_.dims(), "loader: stats for '", embodiment_, "' have ", action_range_.dims(),
        " action dims, the chunk spec has ", spec_.dims(), " (stats computed with another data.rotation?)");
  // The world target's source: a cached kind's array, or the tracks of a point-query kind.
  if (!options_.world_target.empty()) world_kind_ = &targets::target_kind(options_.world_target);
  const targets::TargetKind* kind = world_kind_;
  const bool flow = kind && kind->cache_array.empty();
  if (flow) {
    check(kind->point_sampler && kind->point_dims > 0, "loader: world target '", kind->name,
          "' has no cache array and no point sampler (targets/target_kind.h)");
    point_sampler_ = options_.point_sampler ? options_.point_sampler : kind->point_sampler(Config());
  }
  offsets_.push_back(0);
  for (const auto& entry : entries_) {
    auto ep = std::make_unique<Episode>(entry.path, flow);
    ep->valid = ep->poses.num_valid_frames(spec_);
    ep->wrist = ep->reader.has_camera("wrist_left") && ep->reader.has_camera("wrist_right");
    const auto& tracked = ep->reader.episode().tracked;
    ep->untracked = std::any_of(tracked.begin(), tracked.end(), [](uint8_t v) { return v == 0; });
    if (flow && ep->reader.episode().tracks) {
      ep->tracks = std::make_unique<io::import::PointTracks>(io::import::tracks_from_episode(ep->reader.episode(), entry.path));
    }
    if (kind && !flow) load_cache(*ep, entry);
    offsets_.push_back(offsets_.back() + ep->valid);
    episodes_.push_back(std::move(ep));
  }
  total_ = offsets_.back();
  track_parts_ = flow && std::all_of(episodes_.begin(), episodes_.end(),
                                     [](const auto& e) { return e->tracks && !e->tracks->part.empty(); });
  const auto& first = *episodes_.front();
  for (size_t i = 1; i < episodes_.size(); ++i) {
    const auto& ep = *episodes_[i];
    check(ep.reader.height("ego") == first.reader.height("ego") && ep.reader.width("ego") == first.reader.width("ego"),
          entries_[i].path, ": ego image ", ep.reader.height("ego"), "x", ep.reader.width("ego"), " differs from ",
          entries_[0].path, "'s ", first.reader.height("ego"), "x", first.reader.width("ego"));
    check(ep.wrist == first.wrist, entries_[i].path, ": wrist cameras present = ", ep.wrist, " differs from ",
          entries_[0].path);
  }
  // Every wrist image has the first episode's left-wrist size (make_batch packs them in one tensor).
  for (size_t i = 0; first.wrist && i < episodes_.size(); ++i) {
    for (const char* name : {"wrist_left", "wrist_right"}) {
      const auto& r = episodes_[i]->reader;
      check(r.height(name) == first.reader.height("wrist_left") && r.width(name) == first.reader.width("wrist_left"),
            entries_[i].path, ": ", name, " image ", r.height(name), "x", r.width(name), " differs from ",
            entries_[0].path, "'s wrist_left ", first.reader.height("wrist_left"), "x", first.reader.width("wrist_left"));
    }
  }
}

EmbodimentSource::~EmbodimentSource() = default;

void expect_current_caches(LoaderOptions& options, const Config& config) {
  if (options.world_target.empty() || targets::target_kind(options.world_target).cache_array.empty()) return;
  auto computer = targets::make_target_computer(options.world_target, config);
  for (const auto& [embodiment, _] : options.batch_size) options.cache_versions[embodiment] = computer->version(embodiment);
}

void EmbodimentSource::load_cache(Episode& ep, const io::EpisodeEntry& entry) {
  const std::string& kind = options_.world_target;
  const std::string path = targets::cache_path(entry.dataset_dir, kind, entry.file);
  check(fs::exists(path), path, ": no ", kind, " target cache for ", entry.path, " (run: egowam prepare --targets ",
        kind, " ", entry.dataset_dir, ")");
  const std::string recorded = targets::read_cache_version(path);
  auto version = nlohmann::json::parse(recorded, nullptr, false);
  // The cache must have been made with the encoder, horizon and code the config names now.
  if (auto expected = options_.cache_versions.find(embodiment_);
      expected != options_.cache_versions.end() && expected->second != recorded) {
    auto want = nlohmann::json::parse(expected->second);
    std::string changed;
    for (const auto& [field, value] : want.items()) {
      const std::string had = version.is_object() && version.contains(field) ? version[field].dump() : "(none)";
      if (had != value.dump()) changed += " " + field + " " + had + " -> " + value.dump() + ";";
    }
    fail(path, ": stale ", kind, " target cache:", changed.empty() ? " version record differs;" : changed,
         " re-run egowam prepare --targets ", kind, " ", entry.dataset_dir);
  }
  // The cache must have been made for this embodiment's horizon.
  if (version.is_object() && version.contains("horizon_s")) {
    double cached_horizon = version["horizon_s"].get<double>();
    check(std::abs(cached_horizon - spec_.horizon_s) < 1e-9, path, ": cache horizon_s = ", cached_horizon,
          " but data.horizon_s.", embodiment_, " = ", spec_.horizon_s, " (re-run egowam prepare)");
  }
  ep.cached = std::make_unique<targets::EpisodeTargets>(targets::read_target_cache(path));
  const std::string& key = world_kind_->cache_array;
  check(ep.cached->arrays.count(key), path, ": cache has no '", key, "' array");
  for (size_t row = 0; row < ep.cached->t.size(); ++row) ep.cached_row[ep.cached->t[row]] = static_cast<int64_t>(row);
}

int64_t EmbodimentSource::num_episodes() const { return static_cast<int64_t>(episodes_.size()); }

SampleRef EmbodimentSource::locate(int64_t i) const {
  check(i >= 0 && i < total_, "loader: sample ", i, " out of range [0, ", total_, ")");
  auto it = std::upper_bound(offsets_.begin(), offsets_.end(), i);
  int64_t e = (it - offsets_.begin()) - 1;
  return {e, i - offsets_[e]};
}

int64_t EmbodimentSource::future_frame(int64_t episode, int64_t t) const {
  return data::chunk_last_frame(episodes_[episode]->poses.t_ns(), t, spec_.horizon_ns());
}

namespace {


// A float tensor of zeros filled without ATen: torch::zeros of more than 32k elements runs a
// parallel fill, and from a loader thread that starts an OpenMP team of its own, whose
// spinning threads took half the CPU from the trainer (the DINO arm's [B, 16, 96] targets
// halved its step rate on 2 cores).
torch::Tensor serial_zeros(at::IntArrayRef shape) {
  auto t = torch::empty(shape);
  std::memset(t.data_ptr<float>(), 0, t.numel() * sizeof(float));
  return t;
}

struct Augment {
  int64_t dx = 0, dy = 0;  // crop offset into the edge-padded image, in [0, 2 * shift]
  int shift = 0;           // padding; 0: no shift
  float brightness = 1, contrast = 1;
};

// uint8 [H, W, 3] -> float [3, H, W] in [0, 1] at `out`: the crop at (dx, dy) of the image
// padded by `shift` (edge replicate), its brightness and contrast jittered about its mean and
// clamped to [0, 1]. Plain loops on purpose: per-image ATen ops (replication pad parallelises
// over channels) started OpenMP teams from every loader thread and took ~40 % of a 2-core step.
void augmented_image(const std::vector<uint8_t>& rgb, int64_t h, int64_t w, const Augment& a, float* out) {
  const int64_t n = h * w;
  double sum = 0;
  for (int64_t y = 0; y < h; ++y) {
    const int64_t sy = std::clamp<int64_t>(y + a.dy - a.shift, 0, h - 1);
    for (int64_t x = 0; x < w; ++x) {
      const int64_t sx = std::clamp<int64_t>(x + a.dx - a.shift, 0, w - 1);
      const uint8_t* p = &rgb[3 * (sy * w + sx)];
      for (int64_t c = 0; c < 3; ++c) {
        const float v = p[c] / 255.0f;
        out[c * n + y * w + x] = v;
        sum += v;
      }
    }
  }
  const float mean = static_cast<float>(sum / (3 * n));
  for (int64_t i = 0; i < 3 * n; ++i)
    out[i] = std::clamp(a.brightness * ((out[i] - mean) * a.contrast + mean), 0.0f, 1.0f);
}

}  // namespace

uint64_t sample_seed(uint64_t seed, int64_t index) {  // splitmix64 of the pair
  uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (static_cast<uint64_t>(index) + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::vector<float> EmbodimentSource::raw_actions(const SampleRef& ref) const {
  return episodes_[ref.episode]->poses.action_chunk(ref.t, spec_);
}

model::EmbodimentBatch EmbodimentSource::make_batch(const std::vector<SampleRef>& refs, uint64_t seed,
                                                    int64_t first_index) const {
  const int64_t B = static_cast<int64_t>(refs.size());
  const int64_t H = episodes_.front()->reader.height("ego"), W = episodes_.front()->reader.width("ego");
  const bool wrist = episodes_.front()->wrist;
  const int64_t k = spec_.k, D = spec_.dims();
  std::uniform_int_distribution<int64_t> shift_draw(0, 2 * options_.shift_px);
  std::uniform_real_distribution<double> jitter_draw(1.0 - options_.jitter, 1.0 + options_.jitter);
  std::uniform_real_distribution<float> u_draw(0.0f, 1.0f);
  std::normal_distribution<float> eps_draw(0.0f, 1.0f);
  auto flow_u = torch::empty({B});          // [B] ~ U(0, 1)
  auto flow_eps = torch::empty({B, k, D});  // [B, k, D] ~ N(0, 1)
  auto world_seeds = torch::empty({B}, torch::kInt64);  // [B] the world head's draws
  auto model_seeds = torch::empty({B}, torch::kInt64);  // [B] the trunk's dropout and drop-path

  auto ego = torch::empty({B, 3, H, W});  // [B, 3, H, W]
  torch::Tensor wrist_images;              // [B, 2, 3, h, w]
  int64_t wh = 0, ww = 0;
  if (wrist) {
    wh = episodes_.front()->reader.height("wrist_left");
    ww = episodes_.front()->reader.width("wrist_left");
    wrist_images = torch::empty({B, 2, 3, wh, ww});
  }
  auto actions = torch::empty({B, k, D});  // [B, k, D] normalised
  auto proprio = torch::empty({B, D});     // [B, D] normalised
  // An arm untracked at any frame its chunk spans is masked out of the loss, its proprio 0.
  const bool any_untracked = std::any_of(episodes_.begin(), episodes_.end(), [](const auto& e) { return e->untracked; });
  torch::Tensor action_mask;  // [B, D]
  if (any_untracked) {
    action_mask = torch::empty({B, D});
    std::fill_n(action_mask.data_ptr<float>(), B * D, 1.0f);
  }
  const targets::TargetKind* kind = world_kind_;
  const bool flow = kind && kind->cache_array.empty();
  const int64_t M = options_.world_queries, P = flow ? kind->point_dims : 0;
  // A point-query kind's target: M queries per sample, P values each.
  torch::Tensor flow_target, flow_uv, flow_xyz, flow_mask, flow_valid, flow_part;
  if (flow) {
    flow_target = serial_zeros({B, M, P});  // [B, M, P], e.g. flow3d's metres in the camera frame at t
    flow_uv = serial_zeros({B, M, 2});      // [B, M, 2] pixels
    flow_xyz = serial_zeros({B, M, 3});     // [B, M, 3]
    flow_mask = serial_zeros({B, M});       // [B, M]
    flow_valid = serial_zeros({B});         // [B]
    // What each query lies on, where every episode's tracks record it (255: unknown, padding).
    if (track_parts_) flow_part = torch::full({B, M}, 255, torch::kUInt8);  // [B, M]
  }
  const bool cached = kind && !flow;
  torch::Tensor cached_target, cached_valid;
  std::vector<int64_t> cached_shape;  // per-sample shape, e.g. [C, h, w] or [P, D]
  if (cached) {
    const auto& array = episodes_.front()->cached->arrays.at(kind->cache_array);
    cached_shape.assign(array.shape.begin() + 1, array.shape.end());
    std::vector<int64_t> shape{B};
    shape.insert(shape.end(), cached_shape.begin(), cached_shape.end());
    cached_target = serial_zeros(shape);  // [B, ...]; rows without a target stay 0 and are masked
    cached_valid = serial_zeros({B});     // [B]
  }
  for (int64_t b = 0; b < B; ++b) {
    const auto& ep = *episodes_[refs[b].episode];
    const int64_t t = refs[b].t;
    // Every draw of a sample comes from its own stream: a batch split in shards (ranks) draws
    // what the whole batch would.
    // (`rng`: augmentation and the point queries; `draws`: the heads' flow-matching draws, then the
    // seeds of the world head's draws and of the trunk's dropout.)
    std::mt19937_64 rng(sample_seed(seed, first_index + b)), draws(sample_seed(~seed, first_index + b));
    flow_u.data_ptr<float>()[b] = u_draw(draws);
    float* eps_row = flow_eps.data_ptr<float>() + b * k * D;
    for (int64_t i = 0; i < k * D; ++i) eps_row[i] = eps_draw(draws);
    world_seeds.data_ptr<int64_t>()[b] = static_cast<int64_t>(draws() >> 1);
    model_seeds.data_ptr<int64_t>()[b] = static_cast<int64_t>(draws() >> 1);
    Augment a;
    if (options_.augment) {
      a.shift = options_.shift_px;
      a.dx = shift_draw(rng);
      a.dy = shift_draw(rng);
      a.brightness = static_cast<float>(jitter_draw(rng));
      a.contrast = static_cast<float>(jitter_draw(rng));
    }
    Augment ego_a = a;  // the draws stay the same either way: other samples draw what they did
    if (cached && !options_.shift_cached_targets) {
      ego_a.shift = 0;
      ego_a.dx = ego_a.dy = 0;
    }
    augmented_image(ep.reader.rgb("ego", t), H, W, ego_a, ego.data_ptr<float>() + b * 3 * H * W);
    if (wrist) {
      const char* names[2] = {"wrist_left", "wrist_right"};
      for (int64_t c = 0; c < 2; ++c) {
        augmented_image(ep.reader.rgb(names[c], t), wh, ww, a, wrist_images.data_ptr<float>() + (b * 2 + c) * 3 * wh * ww);
      }
    }
    float* action_row = actions.data_ptr<float>() + b * k * D;
    float* proprio_row = proprio.data_ptr<float>() + b * D;
    ep.poses.action_chunk(t, spec_, action_row);
    action_range_.normalize(action_row, k);
    ep.poses.proprio(t, spec_.rotation, proprio_row);
    proprio_range_.normalize(proprio_row, 1);
    if (ep.untracked) {
      const auto& tracked = ep.reader.episode().tracked;  // [T, 2]
      for (int arm = 0; arm < 2; ++arm) {
        if (data::arm_tracked_over_chunk(tracked, ep.poses.t_ns(), t, spec_.horizon_ns(), arm)) continue;
        std::fill_n(action_mask.data_ptr<float>() + b * D + arm * (D / 2), D / 2, 0.0f);
        std::fill_n(proprio_row + arm * (D / 2), D / 2, 0.0f);
      }
    }
    if (flow && ep.tracks) {
      auto target = point_sampler_(*ep.tracks, t, future_frame(refs[b].episode, t), M, rng());
      // The image was shifted by (shift - dx, shift - dy): move the query pixels with it.
      const float du = static_cast<float>(a.shift - a.dx), dv = static_cast<float>(a.shift - a.dy);
      float* uv = flow_uv.data_ptr<float>() + b * M * 2;
      float* flow_row = flow_target.data_ptr<float>() + b * M * P;
      float* xyz = flow_xyz.data_ptr<float>() + b * M * 3;
      float* mask = flow_mask.data_ptr<float>() + b * M;
      check(static_cast<int64_t>(target.value.size()) == M * P && static_cast<int64_t>(target.query_uv.size()) == M * 2,
            entries_[refs[b].episode].path, ": the ", kind->name, " sampler gave ", target.value.size(), " values for ",
            M, " queries of ", P);
      for (int64_t m = 0; m < M; ++m) {
        uv[2 * m] = target.query_uv[2 * m] + du;
        uv[2 * m + 1] = target.query_uv[2 * m + 1] + dv;
        for (int64_t c = 0; c < P; ++c) flow_row[P * m + c] = target.value[P * m + c];
        for (int c = 0; c < 3; ++c) xyz[3 * m + c] = target.xyz_cam[3 * m + c];
        mask[m] = target.mask[m] ? 1.0f : 0.0f;
        if (flow_part.defined() && target.point_index[m] >= 0)
          flow_part.data_ptr<uint8_t>()[b * M + m] = ep.tracks->part[target.point_index[m]];
      }
      flow_valid.data_ptr<float>()[b] = 1.0f;
    }
    if (cached) {
      auto row = ep.cached_row.find(t);
      const auto& array = ep.cached->arrays.at(kind->cache_array);
      std::vector<int64_t> shape(array.shape.begin() + 1, array.shape.end());
      check(shape == cached_shape, entries_[refs[b].episode].path, ": cached ", kind->name,
            " target shape differs from the first episode's");
      if (row != ep.cached_row.end()) {
        const int64_t per = cached_target.numel() / B;
        std::memcpy(cached_target.data_ptr<float>() + b * per, array.values.data() + row->second * per, per * sizeof(float));
        cached_valid.data_ptr<float>()[b] = 1.0f;
      }
    }
  }
  model::EmbodimentBatch batch;
  batch.embodiment = embodiment_;
  batch.ego = ego;
  if (wrist) batch.wrist = wrist_images;
  batch.proprio = proprio;
  batch.actions = actions;
  batch.action_mask = action_mask;
  batch.flow_u = flow_u;
  batch.flow_eps = flow_eps;
  batch.seeds = model_seeds;
  if (cached) {
    batch.world.target = cached_target;
    batch.world.valid = cached_valid;
    batch.world.seeds = world_seeds;
  }
  if (flow) {
    batch.world.target = flow_target;
    batch.world.valid = flow_valid;
    batch.world.query_uv = flow_uv;
    batch.world.query_xyz = flow_xyz;
    batch.world.point_mask = flow_mask;
    batch.world.query_part = flow_part;
    batch.world.seeds = world_seeds;
  }
  return batch;
}

CoTrainLoader::CoTrainLoader(const std::map<std::string, std::vector<io::EpisodeEntry>>& datasets,
                             const std::map<std::string, data::ChunkSpec>& specs, const data::NormalizerStats& stats,
                             LoaderOptions options)
    : options_(std::move(options)) {
  check(!datasets.empty(), "loader: no datasets");
  if (!options_.world_target.empty()) {
    const auto& kind = targets::target_kind(options_.world_target);  // throws for an unknown kind
    check(!kind.cache_array.empty() || options_.world_queries > 0, "loader: world target '", kind.name, "' draws ",
          options_.world_queries, " query points per sample; it needs at least one");
  }
  for (const auto& [embodiment, entries] : datasets) {
    auto spec = specs.find(embodiment);
    check(spec != specs.end(), "loader: no chunk spec for embodiment '", embodiment, "'");
    if (!options_.batch_size.count(embodiment)) options_.batch_size[embodiment] = 8;
    sources_[embodiment] = std::make_unique<EmbodimentSource>(embodiment, entries, spec->second, stats, options_);
  }
}

CoTrainLoader::~CoTrainLoader() { prefetch_.reset(); }

std::vector<model::EmbodimentBatch> CoTrainLoader::make(int64_t step) const {
  std::vector<model::EmbodimentBatch> batches;
  for (const auto& [embodiment, source] : sources_) {
    uint64_t seed = derive_seed(options_.seed, "loader/" + embodiment + "/" + std::to_string(step));
    std::mt19937_64 rng(seed);
    std::uniform_int_distribution<int64_t> pick(0, source->num_samples() - 1);
    // The global batch of every rank together, drawn the same way for any number of ranks;
    // this rank makes its slice.
    const int64_t per_rank = options_.batch_size.at(embodiment);
    std::vector<SampleRef> refs;
    for (int64_t b = 0; b < per_rank * options_.world_size; ++b) {
      SampleRef ref = source->locate(pick(rng));
      if (b / per_rank == options_.rank) refs.push_back(ref);
    }
    batches.push_back(source->make_batch(refs, rng(), options_.rank * per_rank));
    if (options_.pin_memory) model::for_each_tensor(batches.back(), [](torch::Tensor& t) { t = t.pin_memory(); });
  }
  return batches;
}

void CoTrainLoader::start(int64_t first_step) {
  prefetch_.reset();
  prefetch_ = std::make_unique<OrderedPrefetcher<std::vector<model::EmbodimentBatch>>>(
      [this](int64_t step) { return make(step); }, first_step, options_.workers, options_.depth);
}

std::vector<model::EmbodimentBatch> CoTrainLoader::next(double* waited_s) {
  check(prefetch_ != nullptr, "loader: next() before start()");
  return prefetch_->next(waited_s);
}

const EmbodimentSource& CoTrainLoader::source(const std::string& embodiment) const {
  auto it = sources_.find(embodiment);
  check(it != sources_.end(), "loader: no source for embodiment '", embodiment, "'");
  return *it->second;
}

std::vector<std::string> CoTrainLoader::embodiments() const {
  std::vector<std::string> out;
  for (const auto& [e, s] : sources_) out.push_back(e);
  return out;
}

}  // namespace egowam::train
