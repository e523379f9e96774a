#include "egowam/sim/replay.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/data/synthetic.h"
#include "io/full_disk.h"

namespace egowam::sim {
namespace {

namespace stdfs = std::filesystem;

// Issue 15, finding 10: a video that a full disk truncated looked complete. The replay
// video is checked before it is renamed into place: complete ones pass, a truncated copy
// does not, and on a full disk the write is an error naming the output, with nothing left.
TEST(Replay, AVideoIsCheckedBeforeItCountsAsWritten) {
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_replay_test_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  data::SyntheticOptions options;
  options.length = 30;
  fs::ensure_dir(dir);
  const Episode episode = data::make_synthetic_episode("robot", /*seed=*/3, options);
  const std::string video = fs::join(dir, "ok.mp4");
  write_replay_video(episode, video);
  EXPECT_NO_THROW(check_video_frames(video, episode.length(), video));
  // The first half of the file, as a full disk leaves it.
  const std::string bytes = fs::read_text(video);
  const std::string cut = fs::join(dir, "cut.mp4");
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_THROW(check_video_frames(cut, episode.length(), cut), Error);

  const auto result = testing::on_full_disk(16 * 1024, [&](const std::string& full) {
    write_replay_video(episode, fs::join(full, "replay.mp4"));
  });
  stdfs::remove_all(dir);
  if (!result.skip_reason.empty()) GTEST_SKIP() << "no tmpfs for a full disk: " << result.skip_reason;
  EXPECT_EQ(result.error.find("NOT AN EGOWAM ERROR"), std::string::npos) << result.error;
  EXPECT_NE(result.error.find("replay.mp4"), std::string::npos) << result.error;
  EXPECT_TRUE(result.leftovers.empty()) << result.leftovers.front();
}

}  // namespace
}  // namespace egowam::sim
