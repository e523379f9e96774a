#include "egowam/io/dataset.h"

#include <gtest/gtest.h>

#include "dead_pid.h"
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/data/synthetic.h"
#include "egowam/io/episode_store.h"
#include "egowam/io/inspect.h"
#include "egowam/io/temporaries.h"
#include "io/full_disk.h"

namespace egowam::io {
namespace {
namespace stdfs = std::filesystem;

class DatasetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = stdfs::temp_directory_path() /
           ("egowam_dataset_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    stdfs::remove_all(dir_);
    stdfs::create_directories(dir_);
  }
  void TearDown() override { stdfs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  static data::SyntheticOptions tiny() {
    data::SyntheticOptions options;
    options.length = 6;
    options.height = 16;
    options.width = 16;
    return options;
  }
  // Writes a dataset with `robot` robot and `human` human episodes.
  std::string make(const std::string& name, int robot, int human) {
    std::string dir = path(name);
    data::write_synthetic_dataset(dir, robot, human, 7, tiny());
    return dir;
  }
  static std::string open_error(const std::string& dir) {
    try {
      Dataset::open(dir);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  // Rewrites manifest.json through `edit`.
  static void edit_manifest(const std::string& dir, const std::function<void(nlohmann::json&)>& edit) {
    std::string manifest = fs::join(dir, kManifestName);
    nlohmann::json root = nlohmann::json::parse(fs::read_text(manifest));
    edit(root);
    fs::write_text_atomic(manifest, root.dump(2));
  }

  stdfs::path dir_;
};

TEST_F(DatasetTest, ManifestRoundTrip) {
  DatasetWriterOptions options;
  options.source = "unit-test";
  DatasetWriter writer(path("ds"), options);
  Episode robot = data::make_synthetic_episode("robot", 1, tiny());
  robot.meta.task = "stack";
  robot.meta.scene = "kitchen";
  robot.meta.success = 0;
  Episode human = data::make_synthetic_episode("human", 2, tiny());
  writer.add(robot, "train");
  writer.add(human, "val");
  EXPECT_FALSE(stdfs::exists(path("ds/manifest.json"))) << "manifest before finish()";
  writer.finish();

  nlohmann::json root = nlohmann::json::parse(fs::read_text(path("ds/manifest.json")));
  EXPECT_EQ(root["format"], "egowam-dataset");
  EXPECT_EQ(root["version"], 1);
  EXPECT_EQ(root["source"], "unit-test");
  EXPECT_TRUE(root["created"].is_string());

  Dataset ds = Dataset::open(path("ds"));
  ASSERT_EQ(ds.size(), 2);
  const EpisodeEntry& e0 = ds.episodes()[0];
  EXPECT_EQ(e0.file, "episodes/ep_000000.h5");
  EXPECT_EQ(e0.path, path("ds/episodes/ep_000000.h5"));
  EXPECT_EQ(e0.embodiment, "robot");
  EXPECT_EQ(e0.task, "stack");
  EXPECT_EQ(e0.scene, "kitchen");
  EXPECT_EQ(e0.length, 6);
  EXPECT_EQ(e0.fps, robot.meta.fps);
  EXPECT_EQ(e0.success, 0);
  EXPECT_EQ(e0.split, "train");
  const EpisodeEntry& e1 = ds.episodes()[1];
  EXPECT_EQ(e1.embodiment, "human");
  EXPECT_EQ(e1.split, "val");
  EXPECT_EQ(e1.fps, human.meta.fps);
  // The listed files are the episodes written.
  EXPECT_EQ(io::read_episode_meta(e1.path).embodiment, "human");
  EXPECT_EQ(ds.total_frames(), 12);
  EXPECT_DOUBLE_EQ(ds.total_hours(), (6 / robot.meta.fps + 6 / human.meta.fps) / 3600.0);
  EXPECT_EQ(ds.embodiments(), (std::vector<std::string>{"human", "robot"}));
}

TEST_F(DatasetTest, EpisodesOfEmbodimentAndMissingEmbodiment) {
  Dataset ds = Dataset::open(make("ds", 3, 2));
  EXPECT_EQ(ds.episodes_of("robot").size(), 3u);
  EXPECT_EQ(ds.episodes_of("human").size(), 2u);
  EXPECT_EQ(ds.count_of("robot"), 3);
  EXPECT_EQ(ds.episodes_of("human", "val").size(), 0u);  // round(2 * 0.2) = 0
  EXPECT_EQ(ds.episodes_of("robot", "val").size(), 1u);  // round(3 * 0.2) = 1
  try {
    ds.episodes_of("quadruped");
    FAIL() << "no error";
  } catch (const Error& e) {
    std::string message = e.what();
    EXPECT_NE(message.find("'quadruped'"), std::string::npos) << message;
    EXPECT_NE(message.find(path("ds")), std::string::npos) << message;
    EXPECT_NE(message.find("human, robot"), std::string::npos) << message;
  }
}

TEST_F(DatasetTest, MergesSeveralFolders) {
  std::string robot_dir = make("robot", 2, 0);
  std::string human_dir = make("human", 0, 3);
  Dataset ds = Dataset::open(std::vector<std::string>{robot_dir, human_dir});
  EXPECT_EQ(ds.size(), 5);
  EXPECT_EQ(ds.dirs().size(), 2u);
  EXPECT_EQ(ds.episodes()[0].dataset_dir, robot_dir);
  EXPECT_EQ(ds.episodes()[4].dataset_dir, human_dir);
  EXPECT_EQ(ds.episodes()[4].path, fs::join(human_dir, "episodes/ep_000002.h5"));
  EXPECT_EQ(ds.count_of("human"), 3);
  EXPECT_NE(ds.description().find(" + "), std::string::npos);
}

TEST_F(DatasetTest, MissingListedEpisodeIsNamed) {
  std::string dir = make("ds", 2, 1);
  stdfs::remove(fs::join(dir, "episodes/ep_000001.h5"));
  std::string message = open_error(dir);
  EXPECT_NE(message.find("manifest.json"), std::string::npos) << message;
  EXPECT_NE(message.find("episodes[1]"), std::string::npos) << message;
  EXPECT_NE(message.find("'episodes/ep_000001.h5'"), std::string::npos) << message;
}

TEST_F(DatasetTest, BadManifestsAreNamed) {
  std::string dir = make("ds", 2, 0);
  EXPECT_NE(open_error(path("nowhere")).find("no such dataset folder"), std::string::npos);
  EXPECT_NE(open_error(path("ds/episodes")).find("no manifest.json"), std::string::npos);

  edit_manifest(dir, [](nlohmann::json& j) { j["episodes"][1]["length"] = "long"; });
  std::string message = open_error(dir);
  EXPECT_NE(message.find("episodes[1].length = \"long\", expected an integer"), std::string::npos) << message;

  edit_manifest(dir, [](nlohmann::json& j) {
    j["episodes"][1]["length"] = 6;
    j["episodes"][0].erase("embodiment");
  });
  EXPECT_NE(open_error(dir).find("episodes[0].embodiment is missing"), std::string::npos);

  edit_manifest(dir, [](nlohmann::json& j) {
    j["episodes"][0]["embodiment"] = "robot";
    j["format"] = "lerobot";
  });
  EXPECT_NE(open_error(dir).find("key 'format' = \"lerobot\""), std::string::npos);

  std::ofstream(fs::join(dir, kManifestName)) << "{ not json";
  EXPECT_NE(open_error(dir).find("invalid JSON"), std::string::npos);
}

TEST_F(DatasetTest, UnfinishedWriterLeavesNoManifest) {
  {
    DatasetWriter writer(path("ds"));
    writer.add(data::make_synthetic_episode("robot", 3, tiny()));
    // Destroyed without finish(): like a failed collection. A new folder appears only complete.
  }
  EXPECT_FALSE(stdfs::exists(path("ds")));
  // Into a folder that already holds other files: refused before anything is written (issue 46:
  // it used to write there, and a failed write left half an episode beside the files).
  fs::write_text_atomic(path("ds/notes.txt"), "mine");
  EXPECT_THROW(DatasetWriter writer(path("ds")), Error);
  EXPECT_FALSE(stdfs::exists(path("ds/episodes")));
  EXPECT_FALSE(stdfs::exists(path("ds/manifest.json")));
  EXPECT_EQ(fs::read_text(path("ds/notes.txt")), "mine");
}

TEST_F(DatasetTest, ExistingDatasetNeedsOverwrite) {
  std::string dir = make("ds", 2, 0);
  EXPECT_THROW(DatasetWriter writer(dir), Error);
}

// Issue 46: an overwrite into a folder that holds files but no manifest deleted them, and a write
// that failed there left half an episode. Such a folder is refused, overwrite or not, its files
// kept; one holding only an empty episodes/ (a writer killed before its first episode) is taken.
TEST_F(DatasetTest, AFolderOfOtherFilesIsNeverWrittenInto) {
  fs::write_text_atomic(path("mine/episodes/ep_000000.h5"), "not an episode of ours");
  fs::write_text_atomic(path("mine/notes.txt"), "keep me");
  for (bool overwrite : {false, true}) {
    DatasetWriterOptions o;
    o.overwrite = overwrite;
    try {
      DatasetWriter writer(path("mine"), o);
      ADD_FAILURE() << "a folder of other files was accepted (overwrite " << overwrite << ")";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("holds files but no dataset"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(fs::read_text(path("mine/episodes/ep_000000.h5")), "not an episode of ours");
  EXPECT_EQ(fs::read_text(path("mine/notes.txt")), "keep me");
  fs::ensure_dir(path("killed/episodes"));
  DatasetWriter writer(path("killed"));
  writer.add(data::make_synthetic_episode("robot", 1, tiny()));
  writer.finish();
  EXPECT_EQ(Dataset::open(path("killed")).size(), 1);
}

// Overwriting writes the new dataset beside the old one and swaps it in at finish(): a writer
// stopped before finish() (a failed or killed collection) leaves the old dataset, its target
// caches and stats as they were, and no temporary folder behind.
TEST_F(DatasetTest, OverwriteReplacesTheOldDatasetOnlyAtFinish) {
  std::string dir = make("ds", 2, 0);
  // A target cache of the old episodes (same file names as the new ones will have).
  fs::ensure_dir(fs::join(dir, "targets/flow3d"));
  fs::write_text_atomic(fs::join(dir, "targets/flow3d/ep_000000.h5"), "old");
  const std::string manifest = fs::read_text(fs::join(dir, kManifestName));
  auto temporaries = [&] {
    std::vector<std::string> names;
    for (const auto& item : stdfs::directory_iterator(dir_))
      if (item.path().filename().string().find(".tmp") != std::string::npos) names.push_back(item.path().string());
    return names;
  };
  DatasetWriterOptions options;
  options.overwrite = true;
  {
    DatasetWriter writer(dir, options);
    writer.add(data::make_synthetic_episode("human", 5, tiny()));
    // Stopped before finish(): the old dataset is untouched.
  }
  EXPECT_EQ(fs::read_text(fs::join(dir, kManifestName)), manifest);
  EXPECT_EQ(Dataset::open(dir).size(), 2);
  EXPECT_EQ(fs::read_text(fs::join(dir, "targets/flow3d/ep_000000.h5")), "old");
  EXPECT_EQ(temporaries(), std::vector<std::string>{});
  {
    DatasetWriter writer(dir, options);
    writer.add(data::make_synthetic_episode("human", 5, tiny()));
    EXPECT_EQ(Dataset::open(dir).size(), 2) << "replaced before finish()";
    writer.finish();
  }
  Dataset ds = Dataset::open(dir);
  ASSERT_EQ(ds.size(), 1);
  EXPECT_EQ(ds.episodes()[0].embodiment, "human");
  EXPECT_EQ(ds.episodes()[0].path, fs::join(dir, "episodes/ep_000000.h5"));
  EXPECT_EQ(read_episode_meta(ds.episodes()[0].path).embodiment, "human");
  // The old episodes' target caches went with them (they would pass for the new ones').
  EXPECT_FALSE(stdfs::exists(fs::join(dir, "targets/flow3d/ep_000000.h5")));
  EXPECT_FALSE(stdfs::exists(fs::join(dir, "episodes/ep_000001.h5")));
  EXPECT_EQ(temporaries(), std::vector<std::string>{});
}

// A full disk while collecting (here: replacing a small dataset with a large one) is one
// egowam error naming the episode file, no crash; no temporary is left and the old dataset
// is still there.
TEST_F(DatasetTest, FullDiskIsAnErrorNamingTheFileAndLeavesNoTemporaries) {
  const auto result = testing::on_full_disk(256 * 1024, [](const std::string& dir) {
    const std::string ds = fs::join(dir, "ds");
    data::write_synthetic_dataset(ds, 1, 0, 3, tiny());
    DatasetWriterOptions options;
    options.overwrite = true;
    options.compression = 0;
    data::SyntheticOptions large = tiny();
    large.length = 30;
    large.height = 64;
    large.width = 64;
    try {
      DatasetWriter writer(ds, options);
      for (int i = 0; i < 8; ++i) writer.add(data::make_synthetic_episode("robot", i, large));
      writer.finish();
    } catch (const Error&) {
      if (Dataset::open(ds).size() != 1) fail("the old dataset is gone");
      throw;
    }
  });
  if (!result.skip_reason.empty()) GTEST_SKIP() << "no tmpfs for a full disk: " << result.skip_reason;
  EXPECT_EQ(result.error.find("NOT AN EGOWAM ERROR"), std::string::npos) << result.error;
  EXPECT_NE(result.error.find("/ds/episodes/ep_0000"), std::string::npos) << result.error;
  EXPECT_EQ(result.error.find(".tmp"), std::string::npos) << "names a temporary: " << result.error;
  EXPECT_NE(result.error.find("No space left on device"), std::string::npos) << result.error;
  EXPECT_EQ(result.error.find("the old dataset is gone"), std::string::npos) << result.error;
  for (const std::string& left : result.leftovers) EXPECT_EQ(left.find(".tmp"), std::string::npos) << left;
  EXPECT_NE(std::find(result.leftovers.begin(), result.leftovers.end(), "ds/manifest.json"), result.leftovers.end());
}

using egowam::testing::dead_pid;

// A new writer removes the temporaries killed writers left in and beside its folder (episode
// files, import staging folders), keeps those of live writers, and counts a temporary older
// than the process whose pid it carries as stale (the pid was reused).
TEST_F(DatasetTest, StaleTemporariesOfKilledWritersAreRemovedLiveOnesKept) {
  const std::string dir = path("ds");
  const std::string dead = std::to_string(dead_pid()), me = std::to_string(getpid());
  fs::ensure_dir(fs::join(dir, "episodes"));
  const std::string stale_episode = fs::join(dir, "episodes/ep_000000.h5.tmp-" + dead + "-3");
  const std::string live_episode = fs::join(dir, "episodes/ep_000001.h5.tmp-" + me + "-7");
  const std::string stale_import = dir + ".tmp-" + dead + "-1";
  const std::string reused_pid = dir + ".tmp-" + me + "-9";
  const std::string nested = fs::join(dir, "episodes/ep_000002.h5.tmp-" + me + "-1.tmp-" + dead + "-2");
  const std::string other = path("other.tmp-" + dead + "-1");  // not this folder's
  for (const std::string& p : {stale_episode, live_episode, nested}) fs::write_text_atomic(p, "partial");
  for (const std::string& p : {stale_import, reused_pid, other}) fs::ensure_dir(fs::join(p, "episodes"));
  // Last modified a day before this process started: not written by it.
  stdfs::last_write_time(reused_pid, stdfs::file_time_type::clock::now() - std::chrono::hours(24));
  EXPECT_TRUE(is_stale_temporary(stale_episode));
  EXPECT_FALSE(is_stale_temporary(live_episode));
  EXPECT_FALSE(is_stale_temporary(path("ds/episodes")));  // not a temporary
  // A live writer's temporary is another writer's file in this folder: the new writer sweeps the
  // stale ones, then refuses to write beside the live one (and keeps it).
  EXPECT_THROW(DatasetWriter writer(dir), Error);
  EXPECT_FALSE(stdfs::exists(stale_episode));
  EXPECT_FALSE(stdfs::exists(stale_import));
  EXPECT_FALSE(stdfs::exists(reused_pid));
  EXPECT_FALSE(stdfs::exists(nested));
  EXPECT_TRUE(stdfs::exists(live_episode));
  EXPECT_TRUE(stdfs::exists(other));
  // Once it is gone, the folder (an empty episodes/) takes the new dataset.
  stdfs::remove(live_episode);
  {
    DatasetWriter writer(dir);
    writer.add(data::make_synthetic_episode("robot", 1, tiny()));
    writer.finish();
  }
  EXPECT_EQ(Dataset::open(dir).size(), 1);
}

// The manifest's claims are checked against the files: a length, an embodiment or an fps
// that differs from the episode file is an error naming manifest, entry, key and both values.
TEST_F(DatasetTest, ManifestThatDisagreesWithItsFilesIsAnError) {
  std::string dir = make("ds", 2, 1);
  edit_manifest(dir, [](nlohmann::json& j) { j["episodes"][1]["length"] = 300; });
  std::string message = open_error(dir);
  EXPECT_NE(message.find("manifest.json: episodes[1].length = 300, but "), std::string::npos) << message;
  EXPECT_NE(message.find("ep_000001.h5 has 6 frames (key 'time/t_ns')"), std::string::npos) << message;
  edit_manifest(dir, [](nlohmann::json& j) {
    j["episodes"][1]["length"] = 6;
    j["episodes"][2]["embodiment"] = "robot";
  });
  message = open_error(dir);
  EXPECT_NE(message.find("episodes[2].embodiment = 'robot', but "), std::string::npos) << message;
  EXPECT_NE(message.find("'embodiment' = 'human'"), std::string::npos) << message;
  edit_manifest(dir, [](nlohmann::json& j) { j["episodes"][2]["embodiment"] = "alien"; });
  message = open_error(dir);
  EXPECT_NE(message.find("episodes[2].embodiment = 'alien', expected one of robot, human"), std::string::npos)
      << message;
  edit_manifest(dir, [](nlohmann::json& j) {
    j["episodes"][2]["embodiment"] = "human";
    j["episodes"][0]["fps"] = 7.5;
  });
  EXPECT_NE(open_error(dir).find("episodes[0].fps = 7.5, but "), std::string::npos) << open_error(dir);
}

// A manifest.json that is a folder, or that cannot be read, says so.
TEST_F(DatasetTest, ManifestThatIsAFolderOrUnreadableSaysSo) {
  std::string dir = make("ds", 1, 0);
  stdfs::remove(fs::join(dir, kManifestName));
  stdfs::create_directories(fs::join(dir, kManifestName));
  std::string message = open_error(dir);
  EXPECT_NE(message.find("manifest.json: is a directory"), std::string::npos) << message;
  EXPECT_EQ(message.find("invalid JSON"), std::string::npos) << message;
}

// inspect --png writes into an existing folder only.
TEST_F(DatasetTest, PngIntoMissingFolderIsAnErrorNamingIt) {
  std::string dir = make("ds", 1, 0);
  const std::string episode = fs::join(dir, "episodes/ep_000000.h5");
  const std::string png = path("no/such/folder/frame.png");
  try {
    export_frame_png(episode, "ego", 0, png);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("folder '" + path("no/such/folder") + "' does not exist"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(stdfs::exists(path("no")));
  export_frame_png(episode, "ego", 0, path("frame.png"));
  EXPECT_TRUE(stdfs::exists(path("frame.png")));
}

}  // namespace
}  // namespace egowam::io
