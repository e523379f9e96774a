#include "egowam/core/config_schema.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <set>
#include <sstream>

#include "egowam/core/config.h"
#include "egowam/core/log.h"
#include "egowam/core/options.h"

namespace egowam {
namespace {

using Path = std::vector<std::string>;

// Maps whose keys the user names (embodiments, datasets): any key there is a `*`.
const std::vector<Path> kNamedMaps = {
    {"model", "embodiments"}, {"train", "batch"}, {"train", "data"}, {"data", "horizon_s"}};

// Keys the structs read with a fallback that no shipped preset sets. Each names its reader.
const std::vector<std::string> kOptionalKeys = {
    "data.embodiments",          // data/stats.cpp: embodiments `egowam stats` requires
    "train.data.*",              // train/loader.cpp: embodiment -> dataset folders
    "train.bf16",                // train/trainer.cpp (older form of train.precision: auto)
    "train.val.data.*",          // train/trainer.cpp: held-out validation loss
    "targets.cache_version",     // targets/kinds: extra tag in the cache version
    "targets.flow3d.seed",       // targets/kinds/flow3d_target.cpp: query sampling seed
    "targets.flow2d.*",          // targets/kinds/flow2d_target.cpp: num_queries, seed, points
    "model.world.flow2d.*",      // model/world_heads/flow2d.cpp: points, frequencies, scale
    "targets.pixel.weights",     // targets/kinds/pixel_target.cpp: VAE safetensors
    "targets.dino.weights",      // targets/kinds/dino_target.cpp: ViT safetensors
    "synthetic",                 // data/synthetic.cpp: the procedural test dataset's knobs
    "demo",                      // pipeline/demo.cpp
    "study.pixel_pretrain_steps",  // pipeline/study/plan.cpp: steps of the Pixel-PT head pretraining (default train.steps)
    "study.slurm.*",             // pipeline/study/plan.cpp: each stage job's resources under --launcher slurm
};

// Every option table's keys (core/options.h), listed from src/ at configure time: known in every
// binary, whichever tables it links (cmake/option_keys.cmake).
const std::vector<std::string> kTableKeys = {
#include "option_keys.inc"
};

std::atomic<bool> g_allow_unknown{false};

Path split(const std::string& key) {
  Path parts;
  std::stringstream in(key);
  std::string part;
  while (std::getline(in, part, '.')) parts.push_back(part);
  return parts;
}

std::string join(const Path& path, size_t n) {
  std::string out;
  for (size_t i = 0; i < n && i < path.size(); ++i) out += (i ? "." : "") + path[i];
  return out;
}

// Replaces the component after a named map's prefix with `*`.
Path normalise(Path path) {
  for (const auto& map : kNamedMaps) {
    if (path.size() > map.size() && std::equal(map.begin(), map.end(), path.begin())) path[map.size()] = "*";
  }
  return path;
}

void collect_leaves(const YAML::Node& node, Path& prefix, std::set<Path>& out) {
  if (!node.IsMap() || node.size() == 0) {
    if (!prefix.empty()) out.insert(normalise(prefix));
    return;
  }
  for (const auto& item : node) {
    if (!item.first.IsScalar()) continue;
    std::string key = item.first.Scalar();
    if (prefix.empty() && key == "defaults") continue;
    prefix.push_back(key);
    collect_leaves(item.second, prefix, out);
    prefix.pop_back();
  }
}

class Schema {
 public:
  Schema() {
    std::set<std::string> dirs{std::filesystem::path(EGOWAM_SOURCE_DIR) / "configs", config_dir()};
    for (const auto& dir : dirs) {
      std::error_code ec;
      if (!std::filesystem::is_directory(dir, ec)) continue;
      for (const auto& entry : std::filesystem::recursive_directory_iterator(dir, ec)) {
        if (entry.path().extension() != ".yaml") continue;
        try {
          Path prefix;
          collect_leaves(YAML::LoadFile(entry.path().string()), prefix, leaves_);
        } catch (const YAML::Exception&) {
          // A broken preset is reported when it is loaded; it adds nothing here.
        }
      }
    }
    for (const auto& key : kOptionalKeys) leaves_.insert(split(key));
    for (const auto& key : kTableKeys) leaves_.insert(normalise(split(key)));
    // And the rows registered in this process (a table outside src/, like a test's own).
    for (const auto& option : options::registered_options()) leaves_.insert(normalise(split(option.key)));
  }

  // Known: a map on the way to a leaf, the leaf itself, or anything below a leaf (list
  // elements, and the open subtrees of kOptionalKeys).
  bool known(const Path& key) const {
    Path k = normalise(key);
    for (const auto& leaf : leaves_) {
      size_t n = std::min(k.size(), leaf.size());
      bool match = true;
      for (size_t i = 0; i < n && match; ++i) match = leaf[i] == "*" || leaf[i] == k[i];
      if (match) return true;
    }
    return false;
  }

  std::string closest(const Path& key) const {
    const std::string wanted = join(key, key.size());
    std::string best, text;
    size_t best_distance = std::max<size_t>(2, wanted.size() / 4) + 1;
    for (const auto& leaf : leaves_) {
      // The leaf cut to the key's depth, its wildcards filled from the key (built in place:
      // this runs once per unknown key over every leaf).
      text.clear();
      const size_t depth = std::min(leaf.size(), key.size());
      for (size_t i = 0; i < depth; ++i) {
        if (i) text += '.';
        text += leaf[i] == "*" ? key[i] : leaf[i];
      }
      const size_t gap = text.size() > wanted.size() ? text.size() - wanted.size() : wanted.size() - text.size();
      if (gap >= best_distance) continue;  // the distance is at least the length difference
      const size_t d = edit_distance(wanted, text);
      if (d < best_distance) {
        best_distance = d;
        best = text;
      }
    }
    return best;
  }

 private:
  static size_t edit_distance(const std::string& a, const std::string& b) {
    thread_local std::vector<size_t> row;
    row.assign(b.size() + 1, 0);
    for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
      size_t diagonal = row[0];
      row[0] = i;
      for (size_t j = 1; j <= b.size(); ++j) {
        size_t up = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
        diagonal = up;
      }
    }
    return row[b.size()];
  }

  std::set<Path> leaves_;
};

const Schema& schema() {
  static const Schema instance;
  return instance;
}

// A map key as a name: a plain scalar that key_name_problem accepts.
std::string key_name(const YAML::Node& key, const Path& prefix, const std::string& source) {
  const std::string where = prefix.empty() ? "the top level" : "'" + join(prefix, prefix.size()) + "'";
  if (!key.IsScalar()) fail(source, ": a config key under ", where, " is not a plain name (a list or map as a key)");
  const std::string& name = key.Scalar();
  std::string problem = key_name_problem(name);
  if (!problem.empty()) fail(source, ": config key under ", where, " ", problem);
  return name;
}

void check_names_below(const YAML::Node& node, Path& prefix, const std::string& source) {
  if (node.IsSequence()) {
    for (const auto& item : node) check_names_below(item, prefix, source);
    return;
  }
  if (!node.IsMap()) return;
  for (const auto& item : node) {
    prefix.push_back(key_name(item.first, prefix, source));
    check_names_below(item.second, prefix, source);
    prefix.pop_back();
  }
}

// Bytes of the UTF-8 sequence that starts with `lead` (0 for a byte that cannot start one).
size_t utf8_length(unsigned char lead) {
  if (lead < 0x80) return 1;
  if (lead >= 0xc2 && lead <= 0xdf) return 2;
  if (lead >= 0xe0 && lead <= 0xef) return 3;
  if (lead >= 0xf0 && lead <= 0xf4) return 4;
  return 0;
}

void unknown_below(const YAML::Node& node, Path& prefix, const std::string& source, std::vector<std::string>& out) {
  if (!node.IsMap()) return;
  for (const auto& item : node) {
    std::string key = key_name(item.first, prefix, source);
    if (prefix.empty() && key == "defaults") continue;
    prefix.push_back(key);
    if (!schema().known(prefix))
      out.push_back(join(prefix, prefix.size()));
    else
      unknown_below(item.second, prefix, source, out);
    prefix.pop_back();
  }
}

}  // namespace

void set_allow_unknown_keys(bool allow) { g_allow_unknown = allow; }
bool allow_unknown_keys() { return g_allow_unknown; }

bool is_known_key(const std::string& key) { return schema().known(split(key)); }

std::string closest_known_key(const std::string& key) { return schema().closest(split(key)); }

std::string key_name_problem(const std::string& name) {
  if (name.empty()) return "is empty";
  if (name.size() > kMaxKeyNameBytes)
    return "is " + std::to_string(name.size()) + " bytes long (at most " + std::to_string(kMaxKeyNameBytes) + ")";
  for (size_t i = 0; i < name.size();) {
    const auto c = static_cast<unsigned char>(name[i]);
    if (c < 0x20 || c == 0x7f) return "holds a control character (byte " + std::to_string(i) + ")";
    const size_t n = utf8_length(c);
    bool valid = n != 0 && i + n <= name.size();
    for (size_t j = 1; valid && j < n; ++j) valid = (static_cast<unsigned char>(name[i + j]) & 0xc0) == 0x80;
    if (valid && n == 3) {  // no overlong forms, no UTF-16 surrogates
      const auto second = static_cast<unsigned char>(name[i + 1]);
      valid = !(c == 0xe0 && second < 0xa0) && !(c == 0xed && second >= 0xa0);
    }
    if (valid && n == 4) {  // no overlong forms, nothing past U+10FFFF
      const auto second = static_cast<unsigned char>(name[i + 1]);
      valid = !(c == 0xf0 && second < 0x90) && !(c == 0xf4 && second >= 0x90);
    }
    if (!valid) return "is not valid UTF-8 (byte " + std::to_string(i) + ")";
    i += n;
  }
  return "";
}

void check_key_names(const YAML::Node& node, const std::string& source) {
  Path path;
  check_names_below(node, path, source);
}

std::vector<std::string> unknown_keys(const YAML::Node& node, const std::string& source) {
  Path path;
  std::vector<std::string> out;
  unknown_below(node, path, source, out);
  return out;
}

void check_known_keys(const YAML::Node& node, const std::string& source) {
  for (const auto& key : unknown_keys(node, source)) {
    std::string nearest = closest_known_key(key);
    std::string hint = nearest.empty() ? "" : " (did you mean '" + nearest + "'?)";
    if (allow_unknown_keys()) {
      log_warn(source, ": unknown config key '", key, "'", hint, "; nothing reads it (--allow-unknown)");
    } else {
      fail(source, ": unknown config key '", key, "'", hint, "; pass --allow-unknown to accept it");
    }
  }
}

}  // namespace egowam
