#include "egowam/core/config.h"

#include "egowam/core/log.h"

#include <cstdlib>
#include <filesystem>
#include <algorithm>
#include <sstream>

#include "egowam/core/config_schema.h"
#include "egowam/core/fs.h"

namespace egowam {
namespace {

std::vector<std::string> split_key(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream in(key);
  std::string part;
  while (std::getline(in, part, '.')) {
    if (part.empty()) fail("config key '", key, "' has an empty component");
    std::string problem = key_name_problem(part);
    if (!problem.empty()) fail("config key '", key.substr(0, 2 * kMaxKeyNameBytes), "': a component ", problem);
    parts.push_back(part);
  }
  if (parts.empty()) fail("empty config key");
  return parts;
}

// Deep-merges `over` into `base` (maps merge key by key; anything else replaces).
YAML::Node merge(const YAML::Node& base, const YAML::Node& over) {
  if (!base || !base.IsMap() || !over.IsMap()) return YAML::Clone(over);
  YAML::Node out = YAML::Clone(base);
  for (const auto& item : over) {
    std::string key = item.first.as<std::string>();
    out[key] = merge(out[key], item.second);
  }
  return out;
}

std::string resolve_config_path(const std::string& preset_or_path) {
  if (fs::exists(preset_or_path) && !fs::is_directory(preset_or_path)) return preset_or_path;
  std::string candidate = fs::join(config_dir(), preset_or_path + ".yaml");
  if (fs::exists(candidate)) return candidate;
  fail(preset_or_path, ": no such config file or preset (looked in ", config_dir(), ")");
}

// `open` holds the files being loaded on the way down: a file reached twice through
// different bases (a diamond) is fine, a file that is its own base is a cycle.
YAML::Node load_with_defaults(const std::string& path, std::vector<std::string>& open) {
  std::string canonical = std::filesystem::weakly_canonical(path).string();
  if (std::find(open.begin(), open.end(), canonical) != open.end()) {
    std::string chain;
    for (const auto& file : open) chain += file + " -> ";
    fail(path, ": config 'defaults' form a cycle: ", chain, canonical);
  }
  open.push_back(canonical);
  YAML::Node node;
  try {
    node = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    fail(path, ": invalid YAML: ", e.what());
  }
  if (!node || node.IsNull()) node = YAML::Node(YAML::NodeType::Map);
  if (!node.IsMap()) fail(path, ": top level of a config must be a map");
  YAML::Node merged(YAML::NodeType::Map);
  if (YAML::Node defaults = node["defaults"]) {
    if (!defaults.IsSequence()) fail(path, ": key 'defaults' must be a list of config names");
    for (const auto& base : defaults) {
      if (!base.IsScalar()) fail(path, ": key 'defaults' must be a list of config names");
      merged = merge(merged, load_with_defaults(resolve_config_path(base.as<std::string>()), open));
    }
    node.remove("defaults");
  }
  check_key_names(node, path);
  check_known_keys(node, path);
  open.pop_back();
  return merge(merged, node);
}

}  // namespace

std::string config_dir() {
  if (const char* dir = std::getenv("EGOWAM_CONFIG_DIR")) return dir;
  return fs::join(EGOWAM_SOURCE_DIR, "configs");
}

Config::Config() : root_(YAML::NodeType::Map), source_("<config>") {}

Config::Config(const Config& other)
    : root_(YAML::Clone(other.root_)), source_(other.source_), overrides_(other.overrides_) {}

Config& Config::operator=(const Config& other) {
  if (this != &other) {
    root_ = YAML::Clone(other.root_);
    source_ = other.source_;
    overrides_ = other.overrides_;
  }
  return *this;
}

std::string Config::source() const {
  std::string out = source_;
  for (size_t i = 0; i < overrides_.size(); ++i) out += (i == 0 ? " with " : ", ") + overrides_[i];
  return out;
}

Config Config::load(const std::string& preset_or_path) {
  std::string path = resolve_config_path(preset_or_path);
  std::vector<std::string> open;
  Config config;
  try {
    config.root_ = load_with_defaults(path, open);
  } catch (const YAML::Exception& e) {
    fail(path, ": invalid config: ", e.what());
  }
  config.source_ = path;
  return config;
}

Config Config::from_string(const std::string& yaml, const std::string& source) {
  Config config;
  try {
    config.root_ = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    fail(source, ": invalid YAML: ", e.what());
  }
  if (!config.root_ || config.root_.IsNull()) config.root_ = YAML::Node(YAML::NodeType::Map);
  if (!config.root_.IsMap()) fail(source, ": top level of a config must be a map");
  check_key_names(config.root_, source);
  config.source_ = source;
  return config;
}

void Config::apply_override(const std::string& assignment) {
  auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) fail_usage("override '", assignment, "' is not of the form key=value");
  std::string key = assignment.substr(0, eq);
  std::string text = assignment.substr(eq + 1);
  YAML::Node value;
  try {
    value = YAML::Load(text);
  } catch (const YAML::Exception&) {
    value = YAML::Node(text);
  }
  if (!value || value.IsNull()) value = YAML::Node(text);
  // A map value brings keys of its own (`a={"b": 1}`): they must be names a dump can hold.
  try {
    check_key_names(value, "override " + key);
  } catch (const Error& e) {
    fail_usage(e.what());
  }
  // A misspelt key would be set and then read by nothing, silently.
  if (!is_known_key(key)) {
    std::string nearest = closest_known_key(key);
    std::string hint = nearest.empty() ? "" : " (did you mean '" + nearest + "'?)";
    if (!allow_unknown_keys())
      fail_usage("override ", key, "=", text, ": unknown config key", hint, "; pass --allow-unknown to accept it");
    log_warn("override ", key, "=", text, ": unknown config key", hint, "; nothing reads it (--allow-unknown)");
  }
  set_node(key, value);
  overrides_.push_back(key + "=" + text);
}

void Config::apply_overrides(const std::vector<std::string>& assignments) {
  for (const auto& a : assignments) apply_override(a);
}

YAML::Node Config::find(const std::string& key) const {
  // yaml-cpp's operator[] on a const node returns an invalid (falsy) node when missing.
  std::vector<YAML::Node> path{root_};
  for (const auto& part : split_key(key)) {
    const YAML::Node& cur = path.back();
    if (!cur.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    YAML::Node next = cur[part];
    if (!next) return YAML::Node(YAML::NodeType::Undefined);
    path.push_back(next);
  }
  return path.back();
}

bool Config::has(const std::string& key) const {
  YAML::Node node = find(key);
  return node.IsDefined() && !node.IsNull();
}

void Config::set_node(const std::string& key, const YAML::Node& value) {
  auto parts = split_key(key);
  std::vector<YAML::Node> path{root_};
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node cur = path.back();
    if (!cur[parts[i]] || !cur[parts[i]].IsMap()) cur[parts[i]] = YAML::Node(YAML::NodeType::Map);
    path.push_back(cur[parts[i]]);
  }
  path.back()[parts.back()] = value;
}

Config Config::sub(const std::string& key) const {
  Config out;
  out.source_ = source_ + ":" + key;
  out.overrides_ = overrides_;
  YAML::Node node = find(key);
  if (node && node.IsMap()) out.root_ = YAML::Clone(node);
  return out;
}

std::string Config::dump() const {
  YAML::Emitter emitter;
  emitter << root_;
  return std::string(emitter.c_str()) + "\n";
}

void Config::save(const std::string& path) const { fs::write_text_atomic(path, dump()); }

}  // namespace egowam
