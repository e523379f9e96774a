#pragma once
// All-or-nothing output of an import: a new dataset folder (io/dataset.h: episodes/ plus
// manifest.json) written by io::DatasetWriter under a temporary name and renamed onto
// `dataset_dir` by commit(). If the import fails before commit(), the temporary folder is
// removed and nothing appears at `dataset_dir`. A `dataset_dir` that exists and is not
// empty is an error up front (unless `overwrite`, which replaces it at commit()).
#include <memory>
#include <string>

#include "egowam/core/fs.h"
#include "egowam/io/episode.h"

namespace egowam::io {
class DatasetWriter;
}

namespace egowam::importers {

class EpisodeBatch {
 public:
  /// `source` goes into the manifest ("aria", "robot-log").
  EpisodeBatch(std::string dataset_dir, const std::string& source, int compression, bool overwrite = false);
  ~EpisodeBatch();
  EpisodeBatch(const EpisodeBatch&) = delete;
  EpisodeBatch& operator=(const EpisodeBatch&) = delete;

  /// Writes one episode; returns the path it will have after commit().
  std::string add(const Episode& episode);
  /// Writes the manifest and moves the dataset into place.
  void commit();
  size_t size() const { return count_; }

 private:
  std::string dir_;
  std::unique_ptr<fs::AtomicPath> staging_;
  std::unique_ptr<io::DatasetWriter> writer_;
  size_t count_ = 0;
};

}  // namespace egowam::importers
