#include "egowam/importers/episode_batch.h"

#include <filesystem>

#include "egowam/core/error.h"
#include "egowam/io/dataset.h"
#include "egowam/io/temporaries.h"

namespace egowam::importers {

using namespace io;  // the episode store and dataset folders it writes
namespace stdfs = std::filesystem;

EpisodeBatch::EpisodeBatch(std::string dataset_dir, const std::string& source, int compression, bool overwrite)
    : dir_(std::move(dataset_dir)) {
  while (dir_.size() > 1 && dir_.back() == '/') dir_.pop_back();
  if (dir_.empty()) fail("import: empty output dataset folder");
  // Staging folders of killed imports into the same folder (io/temporaries.h).
  remove_stale_siblings(dir_);
  if (fs::exists(dir_)) {
    if (!fs::is_directory(dir_)) fail(dir_, ": exists and is not a folder (expected a new dataset folder)");
    if (!overwrite && !stdfs::is_empty(dir_))
      fail(dir_, ": exists and is not empty; an import writes a new dataset folder (train on several folders at once)");
    // --overwrite replaces a dataset, never a folder of other files (issue 46).
    if (overwrite && !stdfs::is_empty(dir_) && !fs::exists(fs::join(dir_, kManifestName)))
      fail(dir_, ": holds files but no dataset (", kManifestName, "); --overwrite replaces a dataset only");
  }
  staging_ = std::make_unique<fs::AtomicPath>(dir_);
  io::DatasetWriterOptions options;
  options.source = source;
  options.compression = compression;
  writer_ = std::make_unique<io::DatasetWriter>(staging_->tmp(), options);
}

EpisodeBatch::~EpisodeBatch() = default;

std::string EpisodeBatch::add(const Episode& episode) {
  const io::EpisodeEntry entry = writer_->add(episode);
  ++count_;
  return fs::join(dir_, entry.file);
}

void EpisodeBatch::commit() {
  writer_->finish();
  writer_.reset();
  staging_->commit();
}

}  // namespace egowam::importers
