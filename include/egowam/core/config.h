#pragma once
// Configuration: YAML files under configs/ plus dotted command-line overrides
// (`train.lr=3e-4`), like Hydra. A file may name base configs in `defaults: [a, b]`;
// they are merged first, then the file, then the overrides.
#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

#include "egowam/core/error.h"

namespace egowam {

/// Directory holding the YAML presets: $EGOWAM_CONFIG_DIR, else <source>/configs.
std::string config_dir();

class Config {
 public:
  Config();
  /// Copies are deep: changing a copy never changes the original (yaml-cpp nodes alone
  /// would share their tree).
  Config(const Config& other);
  Config& operator=(const Config& other);
  Config(Config&&) noexcept = default;
  Config& operator=(Config&&) noexcept = default;
  /// Loads a preset name (`smoke` -> configs/smoke.yaml, `model/pixel` -> configs/model/pixel.yaml)
  /// or a path to a YAML file.
  static Config load(const std::string& preset_or_path);
  /// Parses YAML text; `source` names it in error messages.
  static Config from_string(const std::string& yaml, const std::string& source = "<string>");

  /// Applies `a.b.c=value`; the value is parsed as YAML (numbers, lists, strings).
  void apply_override(const std::string& assignment);
  void apply_overrides(const std::vector<std::string>& assignments);

  bool has(const std::string& key) const;
  /// The value at a dotted key; throws naming the source and key when missing or mistyped.
  template <typename T>
  T get(const std::string& key) const {
    YAML::Node node = find(key);
    if (!node) fail(source(), ": missing config key '", key, "'");
    try {
      return node.as<T>();
    } catch (const YAML::Exception&) {
      fail(source(), ": config key '", key, "' = '", YAML::Dump(node), "' has the wrong type");
    }
  }
  /// As get(), with a default when the key is absent.
  template <typename T>
  T get(const std::string& key, const T& fallback) const {
    if (!has(key)) return fallback;
    return get<T>(key);
  }
  /// Sets a dotted key to a value (creating maps on the way).
  template <typename T>
  void set(const std::string& key, const T& value) {
    set_node(key, YAML::Node(value));
  }
  void set_node(const std::string& key, const YAML::Node& value);

  /// The sub-tree at `key` as its own Config (empty map when missing).
  Config sub(const std::string& key) const;
  const YAML::Node& root() const { return root_; }
  /// What error messages name: the file (or text) and the overrides applied to it, e.g.
  /// "configs/sim-small.yaml with train.steps=-1", so that a bad value given on the command
  /// line is not blamed on the preset.
  std::string source() const;
  /// The file (or text) alone: for paths relative to it.
  const std::string& file() const { return source_; }
  std::string dump() const;
  /// Writes the resolved config to `path` atomically.
  void save(const std::string& path) const;

 private:
  YAML::Node find(const std::string& key) const;
  YAML::Node root_;
  std::string source_;
  std::vector<std::string> overrides_;  // "key=value", as applied
};

}  // namespace egowam
