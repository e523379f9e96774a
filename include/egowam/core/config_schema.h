#pragma once
// The known configuration keys, so that a misspelt key is an error instead of a setting
// nothing reads. The schema is every key of the shipped presets (configs/**.yaml, where
// each area documents its struct's keys with their defaults) plus the optional keys that
// the structs read with a fallback and no preset sets (config_schema.cpp). Maps keyed by
// user-chosen names (embodiments, datasets) are wildcards: `train.data.*`.
// tests/core/config_schema_test.cpp scans src/ for every literal dotted key that code
// reads and requires the schema to know it, so a new struct key cannot be forgotten here.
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

/// Every key of `node` (a config tree, without `defaults`) not in the schema, dotted; throws
/// naming `source` for a key that is not a plain name (a list or map, control characters).
std::vector<std::string> unknown_keys(const YAML::Node& node, const std::string& source);

/// Throws (or warns, with --allow-unknown) naming `source` and each unknown key of `node`,
/// with the closest known key.
void check_known_keys(const YAML::Node& node, const std::string& source);

}  // namespace egowam
