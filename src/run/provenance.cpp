#include "egowam/run/provenance.h"

#include <cstdlib>
#include <map>
#include <set>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/options.h"

namespace egowam::run {
namespace {

// A value as comparable text: numbers by value (a saved config writes 3.0e-4 as 0.0003),
// lists element by element, anything else as YAML.
std::string scalar_text(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "(none)";
  if (node.IsScalar()) {
    const std::string& text = node.Scalar();
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (!text.empty() && end == text.c_str() + text.size()) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.17g", value);
      return buf;
    }
    return text;
  }
  if (node.IsSequence()) {
    std::string out = "[";
    for (size_t i = 0; i < node.size(); ++i) out += (i ? ", " : "") + scalar_text(node[i]);
    return out + "]";
  }
  YAML::Emitter out;
  out << YAML::Flow << node;
  return out.c_str();
}

void leaf_values(const YAML::Node& node, const std::string& prefix, std::map<std::string, YAML::Node>& out) {
  if (node.IsMap() && node.size() > 0) {
    for (const auto& item : node)
      leaf_values(item.second, prefix.empty() ? item.first.as<std::string>() : prefix + "." + item.first.as<std::string>(),
                  out);
    return;
  }
  out[prefix] = node;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> training_datasets(const Config& config) {
  std::vector<std::pair<std::string, std::string>> out;
  if (!config.has("train.data")) return out;
  for (const auto& item : config.root()["train"]["data"]) {
    const auto embodiment = item.first.as<std::string>();
    if (item.second.IsSequence()) {
      for (const auto& d : item.second.as<std::vector<std::string>>()) out.emplace_back(embodiment, d);
    } else {
      out.emplace_back(embodiment, item.second.as<std::string>());
    }
  }
  return out;
}

nlohmann::json run_provenance(const Config& config) {
  nlohmann::json j;
  j["code_version"] = code_version();
  nlohmann::json data = nlohmann::json::object();
  for (const auto& [embodiment, dir] : training_datasets(config)) {
    if (!data.contains(embodiment)) data[embodiment] = nlohmann::json::array();
    data[embodiment].push_back({{"dir", dir}, {"fingerprint", dataset_fingerprint(dir)}});
  }
  j["datasets"] = data;
  nlohmann::json encoders = nlohmann::json::object();
  // Every encoder a target kind reads (targets.<kind>.weights) and the vision stem's
  // pretrained backbone (model.vision.<name>_weights).
  std::vector<std::string> keys;
  const YAML::Node& root = config.root();
  if (root["model"] && root["model"]["vision"] && root["model"]["vision"].IsMap())
    for (const auto& entry : root["model"]["vision"]) {
      const std::string name = entry.first.as<std::string>();
      if (name.size() > 8 && name.compare(name.size() - 8, 8, "_weights") == 0) keys.push_back("model.vision." + name);
    }
  if (root["targets"] && root["targets"].IsMap())
    for (const auto& entry : root["targets"])
      if (entry.second.IsMap() && entry.second["weights"]) keys.push_back("targets." + entry.first.as<std::string>() + ".weights");
  for (const auto& key : keys)
    if (config.has(key)) encoders[key] = file_fingerprint(config.get<std::string>(key));
  if (config.has("model.world.init_from")) {
    const std::string from = config.get<std::string>("model.world.init_from");
    encoders["model.world.init_from"] = file_fingerprint(fs::join(from, "weights.safetensors"));  // model/checkpoint.h
  }
  j["encoders"] = encoders;
  return j;
}

nlohmann::json read_run_provenance(const std::string& run_dir) {
  const std::string path = fs::join(run_dir, "provenance.json");
  if (!fs::exists(path)) return nullptr;
  auto j = nlohmann::json::parse(fs::read_text(path), nullptr, false);
  check(!j.is_discarded(), path, ": invalid JSON");
  return j;
}

void write_run_provenance(const std::string& run_dir, const nlohmann::json& record) {
  fs::write_text_atomic(fs::join(run_dir, "provenance.json"), record.dump(2) + "\n");
}

std::vector<std::string> config_differences(const Config& before, const Config& after,
                                            const std::vector<std::string>& ignore) {
  std::map<std::string, YAML::Node> a, b;
  leaf_values(before.root(), "", a);
  leaf_values(after.root(), "", b);
  std::set<std::string> keys;
  for (const auto& [k, _] : a) keys.insert(k);
  for (const auto& [k, _] : b) keys.insert(k);
  std::vector<std::string> out;
  for (const auto& key : keys) {
    bool skipped = false;
    for (const auto& prefix : ignore) skipped |= key == prefix || key.rfind(prefix + ".", 0) == 0;
    if (skipped) continue;
    const bool in_a = a.count(key) > 0, in_b = b.count(key) > 0;
    // A key only one side sets, at its option table's default, changes nothing: a run recorded
    // before the key existed ran at that default.
    if (in_a != in_b && options::is_default_value(key, in_a ? a[key] : b[key])) continue;
    const std::string va = in_a ? scalar_text(a[key]) : "(none)", vb = in_b ? scalar_text(b[key]) : "(none)";
    if (va != vb) out.push_back(key + ": " + va + " -> " + vb);
  }
  return out;
}

std::vector<std::string> json_differences(const nlohmann::json& before, const nlohmann::json& after,
                                          const std::string& prefix) {
  std::vector<std::string> out;
  if (before.is_object() && after.is_object()) {
    std::set<std::string> keys;
    for (const auto& [k, _] : before.items()) keys.insert(k);
    for (const auto& [k, _] : after.items()) keys.insert(k);
    for (const auto& k : keys) {
      const std::string path = prefix.empty() ? k : prefix + "." + k;
      auto sub = json_differences(before.contains(k) ? before[k] : nlohmann::json(),
                                  after.contains(k) ? after[k] : nlohmann::json(), path);
      out.insert(out.end(), sub.begin(), sub.end());
    }
    return out;
  }
  if (before != after)
    out.push_back((prefix.empty() ? "record" : prefix) + ": " + (before.is_null() ? "(none)" : before.dump()) + " -> " +
                  (after.is_null() ? "(none)" : after.dump()));
  return out;
}

std::string join_differences(const std::vector<std::string>& lines, size_t max) {
  std::string out;
  for (size_t i = 0; i < lines.size() && i < max; ++i) out += (i ? "; " : "") + lines[i];
  if (lines.size() > max) out += "; ... (" + std::to_string(lines.size() - max) + " more)";
  return out;
}

}  // namespace egowam::run
