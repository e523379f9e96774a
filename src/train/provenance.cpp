#include "egowam/train/provenance.h"

#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

#include <sys/stat.h>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/dataset.h"

namespace egowam::train {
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

void leaf_values(const YAML::Node& node, const std::string& prefix, std::map<std::string, std::string>& out) {
  if (node.IsMap() && node.size() > 0) {
    for (const auto& item : node)
      leaf_values(item.second, prefix.empty() ? item.first.as<std::string>() : prefix + "." + item.first.as<std::string>(),
                  out);
    return;
  }
  out[prefix] = scalar_text(node);
}

}  // namespace

std::string code_version() { return EGOWAM_VERSION; }

std::string dataset_fingerprint(const std::string& dir) {
  const std::string manifest_path = fs::join(dir, io::kManifestName);
  auto manifest = nlohmann::json::parse(fs::read_text(manifest_path), nullptr, false);
  check(manifest.is_object() && manifest.contains("episodes"), manifest_path, ": not a dataset manifest");
  std::string text = manifest["episodes"].dump();
  for (const auto& episode : manifest["episodes"]) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(fs::join(dir, episode.value("file", "")), ec);
    text += "|" + std::to_string(ec ? -1 : static_cast<long long>(size));
  }
  const std::string settings = fs::join(dir, "collect.json");
  if (fs::exists(settings)) {
    auto j = nlohmann::json::parse(fs::read_text(settings), nullptr, false);
    if (j.is_object()) j.erase("seconds");
    text += "|" + j.dump();
  }
  return fs::hash_hex(text.data(), text.size());
}

std::string file_fingerprint(const std::string& path) {
  if (!fs::exists(path) || fs::is_directory(path)) return "";
  // A study asks for the same checkpoint's fingerprint several times (each evaluation split,
  // its check, the analysis): the hash of a large file (the paper preset's 41.5 M weights are
  // 166 MB) is kept while its device, inode, size and modification and change times stay the
  // same. Small files are hashed anew every time: the file system's clock ticks in milliseconds,
  // and a small file can be replaced, inode and size alike, within one tick.
  constexpr off_t kKeptFrom = off_t{64} << 20;
  struct stat st {};
  const bool keep = ::stat(path.c_str(), &st) == 0 && st.st_size >= kKeptFrom;
  const std::string key = path + "|" + std::to_string(st.st_dev) + "|" + std::to_string(st.st_ino) + "|" +
                          std::to_string(st.st_size) + "|" + std::to_string(st.st_mtim.tv_sec) + "." +
                          std::to_string(st.st_mtim.tv_nsec) + "|" + std::to_string(st.st_ctim.tv_sec) + "." +
                          std::to_string(st.st_ctim.tv_nsec);
  static std::mutex mutex;
  static std::map<std::string, std::string> known;
  if (keep) {
    std::lock_guard<std::mutex> lock(mutex);
    if (auto it = known.find(key); it != known.end()) return it->second;
  }
  const std::string bytes = fs::read_text(path);
  std::string hash = fs::hash_hex(bytes.data(), bytes.size());  // as io::file_hash_hex
  if (keep) {
    std::lock_guard<std::mutex> lock(mutex);
    known[key] = hash;
  }
  return hash;
}

std::string checkpoint_fingerprint(const std::string& checkpoint_dir) {
  // The files model/checkpoint.h names (kWeightsFile, kEmaFile): the weights a policy runs.
  const std::string weights = fs::join(checkpoint_dir, "weights.safetensors");
  check(fs::exists(weights), weights, ": missing (not a checkpoint folder?)");
  std::string fingerprint = file_fingerprint(weights);
  const std::string ema = fs::join(checkpoint_dir, "ema.safetensors");
  if (fs::exists(ema)) fingerprint += "+" + file_fingerprint(ema);
  return fingerprint;
}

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
  for (const char* key : {"targets.pixel.weights", "targets.dino.weights", "model.vision.dino_weights"}) {
    if (config.has(key)) encoders[key] = file_fingerprint(config.get<std::string>(key));
  }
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
  std::map<std::string, std::string> a, b;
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
    const std::string va = a.count(key) ? a[key] : "(none)", vb = b.count(key) ? b[key] : "(none)";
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

}  // namespace egowam::train
