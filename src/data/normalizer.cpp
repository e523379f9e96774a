#include "egowam/data/normalizer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/data/action_chunk.h"
#include "egowam/io/npy.h"

namespace egowam::data {
namespace {
constexpr const char* kStatsFormat = "egowam-stats";
constexpr int kStatsVersion = 2;
}  // namespace

bool QuantileRange::is_degenerate(int64_t d) const {
  if (q99[d] - q01[d] < kMinRange) return true;
  return d < static_cast<int64_t>(degenerate.size()) && degenerate[d] != 0;
}

void QuantileRange::mark_degenerate(const std::vector<double>& floor) {
  check(static_cast<int64_t>(floor.size()) == dims(), "normaliser: ", floor.size(), " range floors for ", dims(),
        " dimensions");
  degenerate.assign(q01.size(), 0);
  for (int64_t d = 0; d < dims(); ++d) degenerate[d] = q99[d] - q01[d] < floor[d] ? 1 : 0;
}

std::vector<int64_t> QuantileRange::degenerate_dims() const {
  std::vector<int64_t> out;
  for (int64_t d = 0; d < dims(); ++d)
    if (is_degenerate(d)) out.push_back(d);
  return out;
}

void QuantileRange::normalize(float* values, int64_t rows) const {
  const int64_t D = dims();
  const double bound = clip > 0 ? clip : std::numeric_limits<double>::infinity();
  for (int64_t r = 0; r < rows; ++r) {
    float* row = values + r * D;
    for (int64_t d = 0; d < D; ++d) {
      if (is_degenerate(d)) {
        row[d] = 0.0f;
        continue;
      }
      const double x = 2.0 * (row[d] - q01[d]) / (q99[d] - q01[d]) - 1.0;
      row[d] = static_cast<float>(std::clamp(x, -bound, bound));
    }
  }
}

void QuantileRange::denormalize(float* values, int64_t rows) const {
  const int64_t D = dims();
  for (int64_t r = 0; r < rows; ++r) {
    float* row = values + r * D;
    for (int64_t d = 0; d < D; ++d) {
      row[d] = is_degenerate(d)
                   ? static_cast<float>(0.5 * (q01[d] + q99[d]))
                   : static_cast<float>((static_cast<double>(row[d]) + 1.0) * 0.5 * (q99[d] - q01[d]) + q01[d]);
    }
  }
}

const QuantileRange& NormalizerStats::at(const std::string& embodiment, const std::string& quantity) const {
  const auto e = ranges.find(embodiment);
  if (e == ranges.end()) {
    std::string known;
    for (const auto& [name, _] : ranges) known += (known.empty() ? "" : ", ") + name;
    fail(source.empty() ? "" : source + ": ", "normaliser stats have no embodiment '", embodiment, "' (have: ",
         known.empty() ? "none" : known, ")");
  }
  const auto q = e->second.find(quantity);
  if (q == e->second.end())
    fail(source.empty() ? "" : source + ": ", "normaliser stats for embodiment '", embodiment, "' have no '", quantity,
         "'");
  return q->second;
}

void NormalizerStats::check_rotation(const std::string& rotation, const std::string& what) const {
  const auto it = attributes.find("rotation");
  if (it == attributes.end() || it->second == rotation) return;
  fail(source.empty() ? "normaliser stats" : source, ": attributes.rotation = '", it->second, "', but ", what, " = '",
       rotation, "' (recompute the stats)");
}

nlohmann::json NormalizerStats::to_json() const {
  nlohmann::json out;
  out["format"] = kStatsFormat;
  out["version"] = kStatsVersion;
  out["attributes"] = nlohmann::json::object();
  for (const auto& [key, value] : attributes) out["attributes"][key] = value;
  out["embodiments"] = nlohmann::json::object();
  for (const auto& [embodiment, quantities] : ranges) {
    for (const auto& [quantity, range] : quantities) {
      std::vector<int> degenerate;
      for (int64_t d = 0; d < range.dims(); ++d) degenerate.push_back(range.is_degenerate(d) ? 1 : 0);
      out["embodiments"][embodiment][quantity] = {{"q01", range.q01},       {"q99", range.q99},
                                                  {"count", range.count},   {"degenerate", degenerate},
                                                  {"clip", range.clip}};
    }
  }
  return out;
}

NormalizerStats NormalizerStats::from_json(const nlohmann::json& json, const std::string& source) {
  NormalizerStats stats;
  try {
    if (!json.is_object() || json.value("format", "") != kStatsFormat) {
      fail(source, ": format is not '", kStatsFormat, "'");
    }
    const int version = json.at("version").get<int>();
    if (version != 1 && version != kStatsVersion)
      fail(source, ": version = ", version, ", this build reads 1 and ", kStatsVersion);
    if (json.contains("attributes")) {
      for (const auto& [key, value] : json.at("attributes").items()) stats.attributes[key] = value.get<std::string>();
    }
    for (const auto& [embodiment, quantities] : json.at("embodiments").items()) {
      for (const auto& [quantity, value] : quantities.items()) {
        const std::string key = "embodiments." + embodiment + "." + quantity;
        QuantileRange range;
        range.q01 = value.at("q01").get<std::vector<double>>();
        range.q99 = value.at("q99").get<std::vector<double>>();
        range.count = value.value("count", int64_t{0});
        if (range.q01.size() != range.q99.size() || range.q01.empty()) {
          fail(source, ": ", key, " has ", range.q01.size(), " q01 and ", range.q99.size(), " q99 values");
        }
        if (version >= 2) {
          for (int v : value.at("degenerate").get<std::vector<int>>()) {
            if (v != 0 && v != 1) fail(source, ": ", key, ".degenerate has value ", v, " (need 0 or 1)");
            range.degenerate.push_back(static_cast<uint8_t>(v));
          }
          if (range.degenerate.size() != range.q01.size())
            fail(source, ": ", key, ".degenerate has ", range.degenerate.size(), " values for ", range.q01.size(),
                 " dimensions");
          range.clip = value.at("clip").get<double>();
          if (!(range.clip >= 0) || !std::isfinite(range.clip))
            fail(source, ": ", key, ".clip = ", range.clip, " (need a finite value >= 0; 0: no clipping)");
        }
        for (size_t d = 0; d < range.q01.size(); ++d) {
          if (!std::isfinite(range.q01[d]) || !std::isfinite(range.q99[d]) || range.q99[d] < range.q01[d]) {
            fail(source, ": ", key, "[", d, "]: q01 = ", range.q01[d], ", q99 = ", range.q99[d],
                 " (need finite q01 <= q99)");
          }
        }
        stats.ranges[embodiment][quantity] = std::move(range);
      }
    }
    // The action layout the attribute claims is the one every range has.
    const auto rotation = stats.attributes.find("rotation");
    if (rotation != stats.attributes.end()) {
      const std::string& rep = rotation->second;
      const int64_t step = step_dims(parse_rotation_rep(rep, source + ": attributes.rotation"));
      for (const auto& [embodiment, quantities] : stats.ranges)
        for (const auto& [quantity, range] : quantities)
          if (range.dims() != step)
            fail(source, ": attributes.rotation = '", rep, "' (", step, " values per step), but embodiments.", embodiment,
                 ".", quantity, " has ", range.dims(), " dimensions");
    }
  } catch (const nlohmann::json::exception& e) {
    fail(source, ": malformed normaliser stats: ", e.what());
  }
  stats.source = source;
  return stats;
}

void NormalizerStats::save(const std::string& path) const { fs::write_text_atomic(path, to_json().dump(2) + "\n"); }

NormalizerStats NormalizerStats::load(const std::string& path) {
  if (fs::is_directory(path)) fail(path, ": is a directory, expected normaliser stats (stats.json)");
  const std::vector<uint8_t> bytes = io::read_binary_file(path);  // errors name the system's reason
  const std::string text(bytes.begin(), bytes.end());
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    fail(path, ": not valid JSON: ", e.what());
  }
  return from_json(json, path);
}

}  // namespace egowam::data
