// io/video (issue 20): MP4s made by Debian's ffmpeg (H.264 with B-frames, AV1) decode to the
// right frames when located by timestamp, seeking into the middle of a multi-episode file as
// LeRobot v3 does; egowam's MP4s decode right in ffmpeg. Each frame carries its index drawn as
// eight black/white blocks, which survive compression.
#include "egowam/io/video.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "error_message.h"
#include "shell.h"

namespace egowam::io::video {
namespace {
namespace stdfs = std::filesystem;
using egowam::testing::error_of;
using egowam::testing::run_command;

constexpr int kW = 64, kH = 64;
constexpr double kFps = 30;

// Frame `index` (0..255): its bits as 8x8 blocks along row 8..15, the rest mid grey.
std::vector<uint8_t> pattern(int index) {
  std::vector<uint8_t> rgb(kW * kH * 3, 128);
  for (int bit = 0; bit < 8; ++bit) {
    const uint8_t v = (index >> bit) & 1 ? 235 : 20;
    for (int y = 8; y < 16; ++y)
      for (int x = 8 * bit; x < 8 * bit + 8; ++x)
        for (int c = 0; c < 3; ++c) rgb[(y * kW + x) * 3 + c] = v;
  }
  return rgb;
}

// The index a decoded frame shows (block centres' brightness).
int index_of(const uint8_t* rgb) {
  int index = 0;
  for (int bit = 0; bit < 8; ++bit) {
    int sum = 0;
    for (int y = 10; y < 14; ++y)
      for (int x = 8 * bit + 2; x < 8 * bit + 6; ++x) sum += rgb[(y * kW + x) * 3 + 1];
    if (sum / 16 > 128) index |= 1 << bit;
  }
  return index;
}

std::string scratch(const std::string& name) {
  const auto dir = stdfs::temp_directory_path() / "video_test";
  stdfs::create_directories(dir);
  return (dir / name).string();
}

// `frames` pattern frames encoded by the ffmpeg program with `codec_args`.
std::string ffmpeg_fixture(const std::string& name, int frames, const std::string& codec_args) {
  const std::string raw = scratch(name + ".rgb"), mp4 = scratch(name + ".mp4");
  {
    std::ofstream out(raw, std::ios::binary);
    for (int i = 0; i < frames; ++i) {
      const auto f = pattern(i);
      out.write(reinterpret_cast<const char*>(f.data()), static_cast<std::streamsize>(f.size()));
    }
  }
  auto [rc, text] = run_command("ffmpeg -nostdin -loglevel error -y -f rawvideo -pix_fmt rgb24 -s " + std::to_string(kW) +
                                "x" + std::to_string(kH) + " -r 30 -i " + raw + " " + codec_args +
                                " -pix_fmt yuv420p " + mp4);
  EXPECT_EQ(rc, 0) << text;
  return mp4;
}

struct Encoded {
  const char* name;
  const char* args;
  const char* codec;
};
class FfmpegFiles : public ::testing::TestWithParam<Encoded> {};

TEST_P(FfmpegFiles, FramesAreFoundByTimestampInAMultiEpisodeFile) {
  const std::string path = ffmpeg_fixture(GetParam().name, 150, GetParam().args);
  Reader video(path);
  EXPECT_EQ(video.codec(), GetParam().codec);
  EXPECT_EQ(video.width(), kW);
  EXPECT_EQ(video.height(), kH);
  EXPECT_NEAR(video.fps(), kFps, 1e-6);
  // Three episodes of 50 frames concatenated (LeRobot v3): episode e spans [50 e / fps, 50 (e + 1) / fps).
  for (int episode : {1, 2, 0}) {
    const double from = 50.0 * episode / kFps;
    std::vector<double> times;
    for (int k = 0; k < 50; k += 7) times.push_back(from + k / kFps);
    const auto frames = video.frames_at(times);
    ASSERT_EQ(frames.size(), times.size());
    for (size_t i = 0; i < times.size(); ++i) {
      const int want = 50 * episode + 7 * static_cast<int>(i);
      EXPECT_EQ(index_of(frames[i].rgb.data()), want) << "episode " << episode << " t " << times[i];
      EXPECT_NEAR(frames[i].time_s, want / kFps, 1e-6);
    }
  }
  // Unsorted and repeated times, a time between two frames (the earlier one is shown), the last frame.
  const auto mixed = video.frames_at({3.0, 0.5, 3.0, 101.5 / kFps, 149 / kFps});
  EXPECT_EQ(index_of(mixed[0].rgb.data()), 90);
  EXPECT_EQ(index_of(mixed[1].rgb.data()), 15);
  EXPECT_EQ(index_of(mixed[2].rgb.data()), 90);
  EXPECT_EQ(index_of(mixed[3].rgb.data()), 101);
  EXPECT_EQ(index_of(mixed[4].rgb.data()), 149);
  const auto all = video.all_frames();
  ASSERT_EQ(all.size(), 150u);
  for (int i = 0; i < 150; ++i) EXPECT_EQ(index_of(all[static_cast<size_t>(i)].rgb.data()), i) << i;
  // Past the end (more than a frame after the last) is an error naming the file.
  const std::string message = error_of([&] { video.frame_at(10.0); });
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find("past the last frame"), std::string::npos) << message;
}

INSTANTIATE_TEST_SUITE_P(Codecs, FfmpegFiles,
                         ::testing::Values(Encoded{"h264_bframes", "-c:v libx264 -g 12 -bf 2 -crf 18", "h264"},
                                           Encoded{"av1", "-c:v libsvtav1 -g 12 -crf 30 -preset 10", "av1"}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(VideoWriter, EgowamMp4sDecodeRightInFfmpegAndHere) {
  const std::string path = scratch("ours.mp4");
  {
    WriterOptions o;
    o.keyframe_interval = 10;
    Writer writer(path, kW, kH, o);
    for (int i = 0; i < 40; ++i) writer.add(pattern(i * 3).data());
    EXPECT_EQ(writer.codec(), "libx264");
    EXPECT_FALSE(fs::exists(path));  // appears only when complete
    writer.finish();
  }
  ASSERT_TRUE(fs::exists(path));
  auto [rc, raw] = run_command("ffmpeg -nostdin -loglevel error -i " + path + " -f rawvideo -pix_fmt rgb24 -", false);
  ASSERT_EQ(rc, 0);
  ASSERT_EQ(raw.size(), static_cast<size_t>(40 * kW * kH * 3));
  for (int i = 0; i < 40; ++i)
    EXPECT_EQ(index_of(reinterpret_cast<const uint8_t*>(raw.data()) + static_cast<size_t>(i) * kW * kH * 3), i * 3) << i;
  Reader video(path);
  EXPECT_EQ(video.codec(), "h264");
  const auto f = video.frame_at(17 / kFps);
  EXPECT_EQ(index_of(f.rgb.data()), 51);
  // Colours survive within video tolerance.
  double err = 0;
  const auto want = pattern(51);
  for (size_t k = 0; k < want.size(); ++k) err = std::max(err, std::abs(double(f.rgb[k]) - double(want[k])));
  EXPECT_LT(err, 40.0);
}

TEST(VideoWriter, AnUnfinishedVideoLeavesNoFile) {
  const std::string path = scratch("unfinished.mp4");
  {
    Writer writer(path, kW, kH);
    writer.add(pattern(1).data());
  }
  EXPECT_FALSE(fs::exists(path));
  for (const auto& entry : stdfs::directory_iterator(stdfs::path(path).parent_path()))
    EXPECT_EQ(entry.path().string().find("unfinished.mp4."), std::string::npos) << entry.path();
  EXPECT_NE(error_of([&] { Writer(scratch("odd.mp4"), 63, 64); }).find("must be positive and even"), std::string::npos);
}

TEST(VideoReader, BrokenFilesAreErrorsNamingTheFile) {
  const std::string good = ffmpeg_fixture("to_break", 60, "-c:v libx264 -g 12");
  const std::string bytes = fs::read_text(good);
  const std::string text = scratch("text.mp4");
  fs::write_text_atomic(text, "not a video at all");
  EXPECT_NE(error_of([&] { Reader r(text); }).find(text), std::string::npos);
  EXPECT_NE(error_of([&] { Reader r(scratch("missing.mp4")); }).find("not found"), std::string::npos);
  // Cut in half: the index (moov, written last) is gone.
  const std::string cut = scratch("cut.mp4");
  fs::write_text_atomic(cut, bytes.substr(0, bytes.size() / 2));
  const std::string message = error_of([&] {
    Reader r(cut);
    r.all_frames();
    r.frame_at(1.9);
  });
  EXPECT_NE(message.find(cut), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

}  // namespace
}  // namespace egowam::io::video
