#pragma once
// World-target kinds: what a world head trains on (its registry entry names one,
// model/world_heads/registry.h). Each kind lives in its own src/targets/kinds/<kind>_target.cpp
// and is listed once in src/targets/target_kind.cpp; `egowam prepare` computes a kind's cache
// through its computer, and the loader (train/loader.h) reads it: a cached kind from the
// named array of its cache, one row per timestep; a point-query kind through its own sampler
// (`point_sampler`), from the episode's point tracks at load time. The loader names no kind.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "egowam/io/episode.h"
#include "egowam/io/import/point_tracks.h"
#include "egowam/targets/cache.h"

namespace egowam {
class Config;
}

namespace egowam::targets {

/// Bumped whenever the way any target is computed changes.
inline constexpr int kTargetsCodeVersion = 1;

/// An encoder-backed computer for one kind (weights loaded once), built from the config.
class TargetComputer {
 public:
  virtual ~TargetComputer() = default;
  /// The kind's name.
  virtual std::string kind() const = 0;
  /// The version record every cache file of this kind carries (JSON text), for `embodiment`.
  virtual std::string version(const std::string& embodiment) const = 0;
  /// Targets of one episode (images included when the kind needs them); `source` names it.
  virtual EpisodeTargets compute(const Episode& episode, const std::string& source) = 0;
};

/// A point-query kind's target for one sample, as the loader hands it to the world head: M
/// query points at frame t and what each of them predicts over [t, t_future], `point_dims`
/// values per point.
struct PointQueryTarget {
  std::vector<float> query_uv;       ///< [M, 2] pixels (u right, v down) in the ego image at t
  std::vector<float> xyz_cam;        ///< [M, 3] the point at t in the camera frame at t, metres
  std::vector<float> value;          ///< [M, point_dims]; 0 where masked
  std::vector<uint8_t> mask;         ///< [M], 1 = known
  std::vector<int32_t> point_index;  ///< [M], the track's index; -1 = padding (too few points)
};

/// One sample's point-query target from an episode's tracks between frames t and t_future:
/// `queries` points, drawn from `seed`.
using PointQuerySampler = std::function<PointQueryTarget(const io::import::PointTracks& tracks, int64_t t,
                                                         int64_t t_future, int64_t queries, uint64_t seed)>;

/// What a kind's picture is drawn from (`egowam viz-targets EPISODE --t T`).
struct PictureInput {
  const Episode* episode = nullptr;
  const CameraStream* camera = nullptr;  ///< the episode's ego camera, images loaded
  std::string episode_path, out_dir;
  int64_t t = 0, t_future = 0;  ///< the frame and its future at the embodiment's horizon
  int scale = 1;                ///< picture pixels per image pixel
};

struct TargetKind {
  std::string name;  ///< pixel | dino | flow3d (`egowam prepare --targets`)
  /// The cache array the loader reads for a cached kind ("latents", "features"); empty for
  /// a point-query kind, which the loader computes from the episode's tracks.
  std::string cache_array;
  /// Whether computing it needs the episode's images (flow3d: tracks and poses only).
  bool needs_images = true;
  /// Builds the kind's computer from `targets.*` (weights paths, query count) and
  /// `data.horizon_s.*`; throws naming the key when weights are missing.
  std::function<std::unique_ptr<TargetComputer>(const Config& config)> computer;
  /// Point-query kinds: the values per query point (flow3d: 3), and the sampler the loader
  /// draws each sample's target with, its options read from the config (`targets.<kind>.*`)
  /// once; throws naming a bad key. Empty for cached kinds.
  int64_t point_dims = 0;
  std::function<PointQuerySampler(const Config& config)> point_sampler;
  /// Cached kinds made by a trained encoder: its name (pipeline/pretrain.h's registry; the
  /// study pretrains it once and writes its path to `weights_key`) and the config key the
  /// computer reads the weights from. Empty for kinds without an encoder.
  std::string encoder, weights_key;
  /// The kind's pictures for `egowam viz-targets`, written under `in.out_dir`; returns the
  /// files written (none, after a warning, when the config lacks what they need). Empty: the
  /// kind draws none.
  std::function<std::vector<std::string>(const Config& config, const PictureInput& in)> picture;
};

/// The kinds' entries, one function per kind file.
TargetKind flow3d_target_kind();
TargetKind flow2d_target_kind();
TargetKind dino_target_kind();
TargetKind pixel_target_kind();

/// Every kind, in registry order.
const std::vector<TargetKind>& target_kind_registry();
/// The kinds' names, in registry order.
std::vector<std::string> target_kinds();
/// The kind named `name`; throws listing the known kinds.
const TargetKind& target_kind(const std::string& name);
/// Splits "flow3d,dino" and validates each name (throws naming the value).
std::vector<std::string> parse_target_kinds(const std::string& list);
/// The computer of `kind` (target_kind(kind).computer(config)).
std::unique_ptr<TargetComputer> make_target_computer(const std::string& kind, const Config& config);

}  // namespace egowam::targets
