#pragma once
// A dataset folder: HDF5 episodes under episodes/ plus manifest.json.
//
//   <dir>/manifest.json     {"format": "egowam-dataset", "version": 1, "created": ISO-8601 UTC,
//                            "source": "...", "episodes": [{"file": "episodes/ep_000000.h5",
//                            "embodiment", "task", "scene", "length", "fps", "success", "split"}]}
//   <dir>/episodes/*.h5     one file per episode (io/episode_store.h)
//   <dir>/stats.json        normaliser (written by `egowam stats`)
//
// The manifest is written last and atomically by DatasetWriter::finish(), so a killed
// collection never leaves a manifest that lists incomplete files (episodes themselves are
// written under temporary names and renamed when complete). A new folder (absent or empty) and
// the replacement of a dataset are written into a temporary sibling folder and moved (swapped)
// in at finish(): until then an old dataset stays complete and usable, and a failure leaves
// nothing at the folder, or the old dataset as it was.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "egowam/io/episode.h"

namespace egowam::fs {
class AtomicPath;
}

namespace egowam::io {

inline constexpr const char* kDatasetFormat = "egowam-dataset";
inline constexpr int kDatasetVersion = 1;
inline constexpr const char* kManifestName = "manifest.json";

/// One manifest entry, resolved against its dataset folder.
struct EpisodeEntry {
  std::string dataset_dir;  // the folder holding manifest.json
  std::string file;         // relative to dataset_dir, as listed ("episodes/ep_000000.h5")
  std::string path;         // dataset_dir/file
  std::string embodiment, task, scene;
  int64_t length = 0;  // frames
  double fps = 0;
  int success = -1;  // 1, 0, -1 unknown
  std::string split = "train";

  double duration_s() const { return fps > 0 ? static_cast<double>(length) / fps : 0.0; }
};

/// Header fields of one manifest.
struct ManifestInfo {
  std::string dir;
  std::string source;   // "synthetic", "sim", "aria", ...
  std::string created;  // ISO-8601 UTC
};

/// The episodes of one or more dataset folders (robot and human datasets are usually
/// separate folders merged into one list for training).
class Dataset {
 public:
  /// Opens one folder: validates manifest.json (format, version, fields and their types,
  /// known embodiment names) and checks that every listed episode file exists and agrees
  /// with its entry (embodiment, fps and length, read from the file's attributes and the
  /// extent of time/t_ns). Errors name the manifest, the entry index, the key and the values.
  static Dataset open(const std::string& dir);
  /// Opens several folders and concatenates their episodes in order.
  static Dataset open(const std::vector<std::string>& dirs);

  /// Appends another dataset's episodes.
  void merge(const Dataset& other);

  const std::vector<std::string>& dirs() const { return dirs_; }
  const std::vector<ManifestInfo>& manifests() const { return manifests_; }
  const std::vector<EpisodeEntry>& episodes() const { return episodes_; }
  int64_t size() const { return static_cast<int64_t>(episodes_.size()); }

  /// Episodes of one embodiment; throws naming the dataset folders and the embodiments
  /// present when there are none (a config naming an embodiment the data lacks).
  std::vector<EpisodeEntry> episodes_of(const std::string& embodiment) const;
  /// Episodes of one embodiment and split (may be empty).
  std::vector<EpisodeEntry> episodes_of(const std::string& embodiment, const std::string& split) const;
  int64_t count_of(const std::string& embodiment) const;
  /// Embodiment names present, sorted.
  std::vector<std::string> embodiments() const;
  int64_t total_frames() const;
  double total_hours() const;
  /// "dir" or "dir1 + dir2" for messages.
  std::string description() const;

 private:
  std::vector<std::string> dirs_;
  std::vector<ManifestInfo> manifests_;
  std::vector<EpisodeEntry> episodes_;
};

/// Writes `dir`/manifest.json atomically listing `entries` (their `file` relative to `dir`).
/// For writers that place the episode files themselves (import-egoverse); DatasetWriter
/// calls it from finish().
void write_manifest(const std::string& dir, const std::string& source, const std::vector<EpisodeEntry>& entries);

/// Options of DatasetWriter.
struct DatasetWriterOptions {
  /// Written into the manifest ("synthetic", "sim", "aria", ...).
  std::string source;
  /// Replace an existing dataset in `dir`: the new one is written beside it and replaces the
  /// whole folder (episodes, manifest, target caches, stats) at finish(); until then, and when
  /// the writer stops early, the old one is untouched. Without it an existing manifest is an
  /// error.
  bool overwrite = false;
  /// Deflate level for images (see io::WriteOptions).
  int compression = 4;
};

/// Writes a dataset folder episode by episode; the manifest is written by finish(). Removes
/// the stale temporaries of killed writers in and beside `dir` first (io/temporaries.h).
class DatasetWriter {
 public:
  DatasetWriter(std::string dir, DatasetWriterOptions options = {});
  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  /// Writes episodes/ep_<index>.h5 and records it in the pending manifest. Returns the entry
  /// (its path is where the episode is once finish() has run).
  EpisodeEntry add(const Episode& episode, const std::string& split = "train");
  /// Writes manifest.json atomically (and, when replacing a dataset, swaps the new folder in
  /// and removes the old one). Further add() calls are an error.
  void finish();

  const std::string& dir() const { return dir_; }
  const std::vector<EpisodeEntry>& entries() const { return entries_; }

 private:
  std::string dir_;
  DatasetWriterOptions options_;
  /// Replacing a dataset: the temporary sibling folder the new one is written into.
  std::unique_ptr<fs::AtomicPath> staging_;
  std::string write_dir_;  // dir_, or staging_'s folder
  std::vector<EpisodeEntry> entries_;
  bool finished_ = false;
};

}  // namespace egowam::io
