// An import's all-or-nothing output (importers/episode_batch.h).
#include "egowam/importers/episode_batch.h"

#include <gtest/gtest.h>

#include "dead_pid.h"
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/dataset.h"

namespace egowam::importers {
namespace {
namespace stdfs = std::filesystem;

std::string scratch(const std::string& name) {
  const auto dir = stdfs::temp_directory_path() / ("episode_batch_" + name);
  stdfs::remove_all(dir);
  return dir.string();
}

data::SyntheticOptions tiny() {
  data::SyntheticOptions options;
  options.length = 6;
  options.height = 16;
  options.width = 16;
  return options;
}

using egowam::testing::dead_pid;

// An import removes the staging folders killed imports into the same folder left.
TEST(EpisodeBatch, AnImportRemovesTheStagingFoldersOfKilledImports) {
  const std::string dir = scratch("imported");
  const std::string stale = dir + ".tmp-" + std::to_string(dead_pid()) + "-0";
  fs::ensure_dir(fs::join(stale, "episodes"));
  fs::write_text_atomic(fs::join(stale, "episodes/ep_000000.h5"), "partial");
  EpisodeBatch batch(dir, "test", 0);
  EXPECT_FALSE(stdfs::exists(stale));
  batch.add(data::make_synthetic_episode("human", 1, tiny()));
  batch.commit();
  EXPECT_EQ(io::Dataset::open(dir).size(), 1);
}

// Nothing appears before commit(); a batch destroyed without it leaves no folder, and a folder
// that holds something is refused; overwrite replaces a dataset (and only a dataset) at commit().
TEST(EpisodeBatch, TheDatasetAppearsWholeAtCommitOrNotAtAll) {
  const std::string dir = scratch("whole");
  {
    EpisodeBatch batch(dir, "test", 0);
    batch.add(data::make_synthetic_episode("human", 1, tiny()));
    EXPECT_FALSE(stdfs::exists(fs::join(dir, "manifest.json")));
  }
  EXPECT_FALSE(stdfs::exists(dir));
  fs::write_text_atomic(fs::join(dir, "note.txt"), "mine");
  EXPECT_THROW(EpisodeBatch(dir, "test", 0), Error);
  EXPECT_THROW(EpisodeBatch(dir, "test", 0, /*overwrite=*/true), Error);  // not a dataset: never replaced
  EXPECT_TRUE(stdfs::exists(fs::join(dir, "note.txt")));
  stdfs::remove(fs::join(dir, "note.txt"));
  {
    EpisodeBatch batch(dir, "test", 0);
    batch.add(data::make_synthetic_episode("human", 1, tiny()));
    batch.commit();
  }
  EpisodeBatch again(dir, "test", 0, /*overwrite=*/true);  // a dataset: replaced at commit
  again.add(data::make_synthetic_episode("human", 2, tiny()));
  again.add(data::make_synthetic_episode("human", 3, tiny()));
  again.commit();
  EXPECT_EQ(io::Dataset::open(dir).size(), 2);
}

}  // namespace
}  // namespace egowam::importers
