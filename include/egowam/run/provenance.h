#pragma once
// Provenance: what produced a reusable stage, so the next step that finds it can tell
// whether reusing it is right. A run records <run>/provenance.json when it starts (code
// version, a fingerprint of every training dataset, a hash of every encoder it reads);
// its config.yaml is the resolved config. An evaluation records its checkpoint's hash and
// its options in summary.json. The study compares these with what it would produce now and
// redoes the stage, naming what changed; it never reuses a stage made under other settings.
// The hashes themselves are run/identity.h's. Torch-free.
#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

#include "egowam/core/config.h"
#include "egowam/run/identity.h"

namespace egowam::run {

/// The train.data folders of `config` as (embodiment, folder) pairs, in the config's order (an
/// embodiment's value is one folder or a list).
std::vector<std::pair<std::string, std::string>> training_datasets(const Config& config);

/// What a run trained from, under `config`: code version, {embodiment: [{dir,
/// fingerprint}]} of train.data, and {config key: hash} of the encoder weights it names.
nlohmann::json run_provenance(const Config& config);

/// The run's recorded provenance (<run>/provenance.json), or null when it has none.
nlohmann::json read_run_provenance(const std::string& run_dir);
void write_run_provenance(const std::string& run_dir, const nlohmann::json& record);

/// The dotted leaf keys whose values differ between two configs, as "key: a -> b" (missing:
/// "(none)"), skipping keys under any of the `ignore` prefixes, and keys one side lacks while
/// the other holds their option table's default (core/options.h): a key added to the presets
/// at its default does not make older runs stale.
std::vector<std::string> config_differences(const Config& before, const Config& after,
                                            const std::vector<std::string>& ignore = {});

/// The differences between two JSON records, as "path: a -> b" lines.
std::vector<std::string> json_differences(const nlohmann::json& before, const nlohmann::json& after,
                                          const std::string& prefix = "");

/// Joins difference lines for a message: "a; b; c" (at most `max` of them, then "...").
std::string join_differences(const std::vector<std::string>& lines, size_t max = 6);

}  // namespace egowam::run
