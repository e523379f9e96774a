#pragma once
// The known configuration keys, so that a misspelt key is an error instead of a setting
// nothing reads. The schema is every row of the option tables (core/options.h), every key of
// the shipped presets (configs/**.yaml), and the optional keys that code outside a table reads
// with a fallback and no preset sets (config_schema.cpp). Maps keyed by
// user-chosen names (embodiments, datasets) are wildcards: `train.data.*`.
// tests/core/config_schema_test.cpp scans src/ for every literal dotted key that code
// reads and requires the schema to know it, so a new struct key cannot be forgotten here.
#include <cstddef>
#include <string>
#include <vector>

namespace YAML {
class Node;
}

namespace egowam {

/// Unknown keys are errors by default; `egowam --allow-unknown` downgrades them to warnings.
void set_allow_unknown_keys(bool allow);
bool allow_unknown_keys();

/// True when the dotted key (or a map above it) is in the schema.
bool is_known_key(const std::string& key);
/// The known key nearest to `key` by edit distance ("" when none is close).
std::string closest_known_key(const std::string& key);

/// The longest config key name (one dotted component), in bytes. A saved config must read
/// back, and yaml-cpp refuses an implicit key longer than 1024 characters once escaped.
inline constexpr size_t kMaxKeyNameBytes = 256;

/// Why `name` cannot be a config key name ("" when it can): empty, longer than
/// kMaxKeyNameBytes, a control character, or not valid UTF-8.
std::string key_name_problem(const std::string& name);

/// Throws naming `source` for any map key of `node` (at any depth, lists included) that
/// is not a plain, valid name (key_name_problem).
void check_key_names(const YAML::Node& node, const std::string& source);

/// Every key of `node` (a config tree, without `defaults`) not in the schema, dotted; throws
/// naming `source` for a key that is not a plain name (a list or map, control characters).
std::vector<std::string> unknown_keys(const YAML::Node& node, const std::string& source);

/// Throws (or warns, with --allow-unknown) naming `source` and each unknown key of `node`,
/// with the closest known key.
void check_known_keys(const YAML::Node& node, const std::string& source);

}  // namespace egowam
