#include "egowam/io/dataset.h"

#include <nlohmann/json.hpp>

#include <fcntl.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <set>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/io/episode_store.h"
#include "egowam/io/npy.h"
#include "egowam/io/temporaries.h"

namespace egowam::io {
namespace {
using nlohmann::json;

std::string utc_now_iso() {
  std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

// Field accessors for one manifest entry; errors name the manifest, the entry and the key.
struct EntryReader {
  const std::string& manifest;
  const json& entry;
  size_t index;

  std::string where(const char* key) const {
    return manifest + ": episodes[" + std::to_string(index) + "]." + key;
  }
  const json* find(const char* key, bool required) const {
    auto it = entry.find(key);
    if (it == entry.end()) {
      if (required) fail(where(key), " is missing");
      return nullptr;
    }
    return &*it;
  }
  std::string string(const char* key, bool required, const std::string& fallback = "") const {
    const json* value = find(key, required);
    if (!value) return fallback;
    if (!value->is_string()) fail(where(key), " = ", value->dump(), ", expected a string");
    return value->get<std::string>();
  }
  int64_t integer(const char* key, bool required, int64_t fallback = 0) const {
    const json* value = find(key, required);
    if (!value) return fallback;
    if (!value->is_number_integer()) fail(where(key), " = ", value->dump(), ", expected an integer");
    return value->get<int64_t>();
  }
  double number(const char* key, bool required, double fallback = 0) const {
    const json* value = find(key, required);
    if (!value) return fallback;
    if (!value->is_number()) fail(where(key), " = ", value->dump(), ", expected a number");
    return value->get<double>();
  }
};

}  // namespace

Dataset Dataset::open(const std::string& dir) {
  if (!fs::is_directory(dir)) fail(dir, ": no such dataset folder");
  const std::string manifest = fs::join(dir, kManifestName);
  if (!fs::exists(manifest)) fail(dir, ": no ", kManifestName, " (not an egowam dataset folder, or its collection did not finish)");
  if (fs::is_directory(manifest)) fail(manifest, ": is a directory, expected the dataset's manifest file");
  json root;
  try {
    const std::vector<uint8_t> bytes = read_binary_file(manifest);  // errors name the system's reason
    root = json::parse(bytes.begin(), bytes.end());
  } catch (const json::exception& e) {
    fail(manifest, ": invalid JSON: ", e.what());
  }
  if (!root.is_object()) fail(manifest, ": expected a JSON object at the top level");
  auto format = root.find("format");
  if (format == root.end() || !format->is_string() || format->get<std::string>() != kDatasetFormat)
    fail(manifest, ": key 'format' = ", format == root.end() ? "(missing)" : format->dump(), ", expected \"",
         kDatasetFormat, "\"");
  auto version = root.find("version");
  if (version == root.end() || !version->is_number_integer() || version->get<int>() < 1 ||
      version->get<int>() > kDatasetVersion)
    fail(manifest, ": key 'version' = ", version == root.end() ? "(missing)" : version->dump(),
         ", this build reads versions 1..", kDatasetVersion);
  auto episodes = root.find("episodes");
  if (episodes == root.end() || !episodes->is_array())
    fail(manifest, ": key 'episodes' = ", episodes == root.end() ? "(missing)" : episodes->dump().substr(0, 60),
         ", expected a list");

  Dataset dataset;
  dataset.dirs_.push_back(dir);
  ManifestInfo info{dir, "", ""};
  if (root.contains("source") && root["source"].is_string()) info.source = root["source"].get<std::string>();
  if (root.contains("created") && root["created"].is_string()) info.created = root["created"].get<std::string>();
  dataset.manifests_.push_back(info);
  std::set<std::string> seen;
  for (size_t i = 0; i < episodes->size(); ++i) {
    const json& item = (*episodes)[i];
    if (!item.is_object()) fail(manifest, ": episodes[", i, "] = ", item.dump().substr(0, 60), ", expected an object");
    EntryReader read{manifest, item, i};
    EpisodeEntry entry;
    entry.dataset_dir = dir;
    entry.file = read.string("file", true);
    if (entry.file.empty() || entry.file[0] == '/' || entry.file.find("..") != std::string::npos)
      fail(read.where("file"), " = '", entry.file, "', expected a path inside the dataset folder");
    if (!seen.insert(entry.file).second) fail(read.where("file"), " = '", entry.file, "' is listed twice");
    entry.path = fs::join(dir, entry.file);
    entry.embodiment = read.string("embodiment", true);
    if (entry.embodiment.empty()) fail(read.where("embodiment"), " is empty");
    check_embodiment(entry.embodiment, read.where("embodiment"));
    entry.task = read.string("task", false);
    entry.scene = read.string("scene", false);
    entry.length = read.integer("length", true);
    if (entry.length <= 0) fail(read.where("length"), " = ", entry.length, ", expected > 0");
    entry.fps = read.number("fps", true);
    if (!(entry.fps > 0) || !std::isfinite(entry.fps)) fail(read.where("fps"), " = ", entry.fps, ", expected > 0");
    entry.success = static_cast<int>(read.integer("success", false, -1));
    if (entry.success < -1 || entry.success > 1)
      fail(read.where("success"), " = ", entry.success, ", expected 1, 0 or -1");
    entry.split = read.string("split", false, "train");
    if (!fs::exists(entry.path))
      fail(manifest, ": episodes[", i, "] file '", entry.file, "' does not exist (", entry.path, ")");
    // The manifest's claims against the file (attributes and the extent of time/t_ns only).
    int64_t frames = 0;
    const EpisodeMeta meta = read_episode_meta(entry.path, &frames);
    if (frames != entry.length)
      fail(read.where("length"), " = ", entry.length, ", but ", entry.path, " has ", frames, " frames (key 'time/t_ns')");
    if (meta.embodiment != entry.embodiment)
      fail(read.where("embodiment"), " = '", entry.embodiment, "', but ", entry.path, " has attribute 'embodiment' = '",
           meta.embodiment, "'");
    if (std::abs(meta.fps - entry.fps) > 1e-9 * std::max(1.0, meta.fps))
      fail(read.where("fps"), " = ", entry.fps, ", but ", entry.path, " has attribute 'fps' = ", meta.fps);
    dataset.episodes_.push_back(std::move(entry));
  }
  return dataset;
}

Dataset Dataset::open(const std::vector<std::string>& dirs) {
  if (dirs.empty()) fail("no dataset folders given");
  Dataset dataset = open(dirs[0]);
  for (size_t i = 1; i < dirs.size(); ++i) dataset.merge(open(dirs[i]));
  return dataset;
}

void Dataset::merge(const Dataset& other) {
  dirs_.insert(dirs_.end(), other.dirs_.begin(), other.dirs_.end());
  manifests_.insert(manifests_.end(), other.manifests_.begin(), other.manifests_.end());
  episodes_.insert(episodes_.end(), other.episodes_.begin(), other.episodes_.end());
}

std::vector<EpisodeEntry> Dataset::episodes_of(const std::string& embodiment) const {
  std::vector<EpisodeEntry> out;
  for (const auto& e : episodes_)
    if (e.embodiment == embodiment) out.push_back(e);
  if (out.empty()) {
    std::string present;
    for (const auto& name : embodiments()) present += (present.empty() ? "" : ", ") + name;
    fail(description(), ": no episodes of embodiment '", embodiment, "' (present: ",
         present.empty() ? "none" : present, ")");
  }
  return out;
}

std::vector<EpisodeEntry> Dataset::episodes_of(const std::string& embodiment, const std::string& split) const {
  std::vector<EpisodeEntry> out;
  for (const auto& e : episodes_)
    if (e.embodiment == embodiment && e.split == split) out.push_back(e);
  return out;
}

int64_t Dataset::count_of(const std::string& embodiment) const {
  return std::count_if(episodes_.begin(), episodes_.end(),
                       [&](const EpisodeEntry& e) { return e.embodiment == embodiment; });
}

std::vector<std::string> Dataset::embodiments() const {
  std::set<std::string> names;
  for (const auto& e : episodes_) names.insert(e.embodiment);
  return {names.begin(), names.end()};
}

int64_t Dataset::total_frames() const {
  int64_t total = 0;
  for (const auto& e : episodes_) total += e.length;
  return total;
}

double Dataset::total_hours() const {
  double seconds = 0;
  for (const auto& e : episodes_) seconds += e.duration_s();
  return seconds / 3600.0;
}

std::string Dataset::description() const {
  std::string out;
  for (const auto& d : dirs_) out += (out.empty() ? "" : " + ") + d;
  return out.empty() ? "(empty dataset)" : out;
}

// -----------------------------------------------------------------------------------------

namespace {
// Puts the complete folder `fresh` in place of `dir`; the old folder ends at `fresh`'s path
// (removed by its caller). Atomic where the file system can exchange two names (Linux
// renameat2); elsewhere the old folder is moved aside first and moved back if the new one
// cannot be moved in.
void swap_in(const std::string& fresh, const std::string& dir) {
  if (renameat2(AT_FDCWD, fresh.c_str(), AT_FDCWD, dir.c_str(), RENAME_EXCHANGE) == 0) return;
  if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP)
    fail(dir, ": cannot replace the dataset with the new one (", fresh, "): ", std::strerror(errno));
  fs::AtomicPath aside(dir);
  std::error_code ec;
  std::filesystem::rename(dir, aside.tmp(), ec);
  if (ec) fail(dir, ": cannot move the old dataset aside: ", ec.message());
  std::filesystem::rename(fresh, dir, ec);
  if (ec) {
    std::error_code back;
    std::filesystem::rename(aside.tmp(), dir, back);
    fail(dir, ": cannot move the new dataset into place (", fresh, "): ", ec.message());
  }
  std::filesystem::rename(aside.tmp(), fresh, ec);
}
}  // namespace

DatasetWriter::DatasetWriter(std::string dir, DatasetWriterOptions options)
    : dir_(std::move(dir)), options_(std::move(options)) {
  while (dir_.size() > 1 && dir_.back() == '/') dir_.pop_back();
  if (dir_.empty()) fail("dataset writer: empty output folder");
  // What killed writers left: temporary copies of this folder beside it, episodes in it.
  remove_stale_siblings(dir_);
  remove_stale_temporaries(dir_);
  remove_stale_temporaries(fs::join(dir_, "episodes"));
  const std::string manifest = fs::join(dir_, kManifestName);
  const bool existing = fs::exists(manifest);
  if (existing && !options_.overwrite)
    fail(dir_, ": already holds a dataset (", kManifestName, "); choose another folder or overwrite");
  std::error_code ec;
  // A folder with files but no manifest is not a dataset: nothing here replaces it, with or
  // without overwrite (issue 46: an overwrite deleted the files a folder held, and a failed write
  // left half an episode in it). An empty episodes/ alone is what a writer killed before its
  // first episode left.
  if (!existing && fs::is_directory(dir_) && !std::filesystem::is_empty(dir_, ec)) {
    for (const auto& item : std::filesystem::directory_iterator(dir_, ec))
      if (item.path().filename() != "episodes" || !std::filesystem::is_empty(item.path(), ec))
        fail(dir_, ": holds files but no dataset (", kManifestName, ", e.g. '", item.path().filename().string(),
             "'); choose another folder (overwriting replaces a dataset only)");
  } else if (!existing && fs::exists(dir_) && !fs::is_directory(dir_)) {
    fail(dir_, ": exists and is not a folder");
  }
  // The new dataset goes beside the folder (and an old dataset in it, which stays complete until
  // finish()): a writer that stops early leaves nothing at `dir`.
  const std::string target = std::filesystem::weakly_canonical(std::filesystem::absolute(dir_)).string();
  staging_ = std::make_unique<fs::AtomicPath>(target);
  write_dir_ = staging_->tmp();
  fs::ensure_dir(fs::join(write_dir_, "episodes"));
}

DatasetWriter::~DatasetWriter() {
  if (!finished_ && !entries_.empty()) {
    if (staging_)
      log_warn(dir_, ": dataset writer stopped before finish(); nothing written there (", entries_.size(),
               " episode files removed)");
    else
      log_warn(dir_, ": dataset writer stopped before finish(); no manifest written, so its ", entries_.size(),
               " episode files are not part of a dataset");
  }
}

EpisodeEntry DatasetWriter::add(const Episode& episode, const std::string& split) {
  if (finished_) fail(dir_, ": dataset already finished; cannot add episodes");
  char name[40];
  std::snprintf(name, sizeof(name), "episodes/ep_%06zu.h5", entries_.size());
  EpisodeEntry entry;
  entry.dataset_dir = dir_;
  entry.file = name;
  entry.path = fs::join(dir_, entry.file);
  entry.embodiment = episode.meta.embodiment;
  entry.task = episode.meta.task;
  entry.scene = episode.meta.scene;
  entry.length = episode.length();
  entry.fps = episode.meta.fps;
  entry.success = episode.meta.success;
  entry.split = split;
  io::WriteOptions write_options;
  write_options.compression = options_.compression;
  try {
    io::write_episode(fs::join(write_dir_, entry.file), episode, write_options);
  } catch (const Error& e) {
    if (write_dir_ == dir_) throw;
    // Name the episode where it would have been, not the temporary folder (removed on unwinding).
    std::string message = e.what();
    for (size_t at = message.find(write_dir_); at != std::string::npos; at = message.find(write_dir_, at + dir_.size()))
      message.replace(at, write_dir_.size(), dir_);
    throw Error(message);
  }
  entries_.push_back(entry);
  return entry;
}

void write_manifest(const std::string& dir, const std::string& source, const std::vector<EpisodeEntry>& entries) {
  json episodes = json::array();
  for (const auto& e : entries)
    episodes.push_back({{"file", e.file},
                        {"embodiment", e.embodiment},
                        {"task", e.task},
                        {"scene", e.scene},
                        {"length", e.length},
                        {"fps", e.fps},
                        {"success", e.success},
                        {"split", e.split}});
  json root = {{"format", kDatasetFormat},
               {"version", kDatasetVersion},
               {"created", utc_now_iso()},
               {"source", source},
               {"episodes", episodes}};
  fs::write_text_atomic(fs::join(dir, kManifestName), root.dump(2) + "\n");
}

void DatasetWriter::finish() {
  if (finished_) return;
  write_manifest(write_dir_, options_.source, entries_);
  if (staging_ && !fs::exists(staging_->final_path())) {
    staging_->commit();
  } else if (staging_) {
    swap_in(staging_->tmp(), staging_->final_path());
    // staging_'s path now holds the old folder: removed here (and by its destructor otherwise).
    std::error_code ec;
    std::filesystem::remove_all(staging_->tmp(), ec);
    if (ec) log_warn(staging_->tmp(), ": cannot remove the replaced dataset: ", ec.message());
  }
  staging_.reset();
  finished_ = true;
}

}  // namespace egowam::io
