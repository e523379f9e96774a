#pragma once
// Quantile normalisation per embodiment and per dimension (paper Sec. 3.1):
// x_norm = 2 (x - q01) / (q99 - q01) - 1, so q01 -> -1 and q99 -> +1, then clipped to
// [-clip, clip] (clip 0: not clipped). A *degenerate* dimension, one whose range q99 - q01 is
// below its physical floor (data/stats.h: 1 mm, 0.5 deg, 1e-3 of closure by default), maps to
// 0 and inverts to its midpoint (q01 + q99) / 2: dividing by a range of IK jitter or of an idle
// finger settling (1e-6) would amplify noise 10^6-fold into the loss. Saved as stats.json and
// inside every checkpoint.
//
// stats.json (version 2; version 1 files, without degenerate/clip, still load: their dims
// below kMinRange are degenerate and nothing is clipped, as they were trained):
//   {"format": "egowam-stats", "version": 2, "attributes": {"rotation": "ypr", ...},
//    "embodiments": {"robot": {"action": {"q01": [...], "q99": [...], "count": N,
//                                         "degenerate": [0, 1, ...], "clip": 2.0},
//                              "proprio": {...}}, "human": {...}}}
#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace egowam::data {

/// Per-dimension 1st/99th percentiles of one quantity (e.g. "action") for one embodiment.
struct QuantileRange {
  /// Ranges below this are degenerate whatever `degenerate` says (and in version-1 files).
  static constexpr double kMinRange = 1e-6;
  std::vector<double> q01, q99;
  /// [D] 1 where the dimension is degenerate (maps to 0); empty: by kMinRange only.
  std::vector<uint8_t> degenerate;
  /// Bound on |normalised value|; 0: no clipping.
  double clip = 0;
  /// Number of rows the quantiles were computed over (0 when unknown).
  int64_t count = 0;

  int64_t dims() const { return static_cast<int64_t>(q01.size()); }
  bool is_degenerate(int64_t d) const;
  /// Marks dimension d degenerate where q99 - q01 < floor[d] (floor has dims() values).
  void mark_degenerate(const std::vector<double>& floor);
  /// Indices of the degenerate dimensions.
  std::vector<int64_t> degenerate_dims() const;
  /// In place over rows of `dims()` values: x -> [-1, 1] at the quantiles, clipped.
  void normalize(float* values, int64_t rows) const;
  /// The inverse of normalize() (exact inside the clip bound; degenerate dims -> midpoint).
  void denormalize(float* values, int64_t rows) const;
};

/// Stats for a dataset: embodiment -> quantity ("action", "proprio") -> range.
struct NormalizerStats {
  std::map<std::string, std::map<std::string, QuantileRange>> ranges;
  /// How the stats were made (e.g. "rotation" -> "ypr", "chunk_k" -> "100",
  /// "horizon_s.robot" -> "1.5", "dataset" -> path), checked by users of the stats.
  std::map<std::string, std::string> attributes;
  /// The file the stats were read from ("" when computed), named in errors.
  std::string source;

  /// The range for (embodiment, quantity); throws naming the file and both when absent.
  const QuantileRange& at(const std::string& embodiment, const std::string& quantity) const;
  /// Throws naming the file and both values unless the stats were made with action rotation
  /// representation `rotation` ("ypr", "rot6d"); `what` names where that comes from
  /// ("<config>: data.rotation"). Stats without a rotation attribute pass.
  void check_rotation(const std::string& rotation, const std::string& what) const;
  nlohmann::json to_json() const;
  /// `source` names the file in error messages. Checks every value, and that a rotation
  /// attribute agrees with the dimensions of every range (ypr: 14, rot6d: 20 per step).
  static NormalizerStats from_json(const nlohmann::json& json, const std::string& source);
  void save(const std::string& path) const;  // atomic
  static NormalizerStats load(const std::string& path);
};

}  // namespace egowam::data
