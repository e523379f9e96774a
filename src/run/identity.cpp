#include "egowam/run/identity.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <mutex>
#include <vector>

#include <sys/stat.h>

#include <nlohmann/json.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/dataset.h"

namespace egowam::run {

std::string code_version() { return EGOWAM_VERSION; }

std::string dataset_fingerprint(const std::string& dir) {
  const std::string manifest_path = fs::join(dir, io::kManifestName);
  auto manifest = nlohmann::json::parse(fs::read_text(manifest_path), nullptr, false);
  check(manifest.is_object() && manifest.contains("episodes"), manifest_path, ": not a dataset manifest");
  std::string text = manifest["episodes"].dump();
  // Each episode file by content (issue 46 item 8: a re-import with another gripper map kept
  // every file's size, and train --resume took it for the same data).
  for (const auto& episode : manifest["episodes"]) text += "|" + file_fingerprint(fs::join(dir, episode.value("file", "")));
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
  std::string hash = fs::hash_hex(bytes.data(), bytes.size());
  if (keep) {
    std::lock_guard<std::mutex> lock(mutex);
    known[key] = hash;
  }
  return hash;
}

std::string file_hash(const std::string& path) {
  check(fs::exists(path) && !fs::is_directory(path), path, ": missing (cannot hash it)");
  return file_fingerprint(path);
}

std::string folder_fingerprint(const std::string& dir) {
  check(fs::is_directory(dir), dir, ": not a folder (cannot fingerprint it)");
  std::vector<std::string> lines;
  for (const auto& item : std::filesystem::recursive_directory_iterator(dir)) {
    if (!item.is_regular_file()) continue;
    lines.push_back(std::filesystem::relative(item.path(), dir).string() + " " + file_fingerprint(item.path().string()));
  }
  std::sort(lines.begin(), lines.end());
  std::string all;
  for (const auto& line : lines) all += line + "\n";
  return fs::hash_hex(all.data(), all.size());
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

}  // namespace egowam::run
