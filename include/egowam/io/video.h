#pragma once
// Video files through FFmpeg's libavformat / libavcodec (Debian's, with H.264 by x264 and AV1
// by dav1d, libaom and SVT-AV1): frames located by presentation time, as LeRobot's datasets
// address them (issue 20), and encoding for export. Torch-free.
//
// Reading seeks to the keyframe at or before the wanted time and decodes forward; the frame
// returned for time t is the last one whose presentation time is <= t + tolerance. Several
// increasing times are read in one pass (no re-seek while the next wanted time is ahead).
// Every problem (no video stream, an undecodable packet, a time before the first frame or
// past the last) is one egowam::Error naming the file.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace egowam::io::video {

struct Frame {
  double time_s = 0;  // presentation time in seconds, from the stream's start
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // height x width x 3, row-major
};

class Reader {
 public:
  explicit Reader(const std::string& path);
  ~Reader();
  Reader(Reader&&) noexcept;
  Reader& operator=(Reader&&) noexcept;

  const std::string& path() const;
  int width() const;
  int height() const;
  double fps() const;         // the stream's average frame rate
  double duration_s() const;  // the container's duration (0 when it does not say)
  std::string codec() const;  // "h264", "av1", ...

  /// The frames shown at `times_s` (each: the last frame with time <= t + tolerance_s).
  std::vector<Frame> frames_at(const std::vector<double>& times_s, double tolerance_s = 1e-4);
  Frame frame_at(double time_s, double tolerance_s = 1e-4) { return frames_at({time_s}, tolerance_s).front(); }
  /// Every frame in order.
  std::vector<Frame> all_frames();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct WriterOptions {
  double fps = 30;
  /// Encoder: "auto" (libx264, else libsvtav1, else libaom-av1, else mpeg4) or an FFmpeg name.
  std::string codec = "auto";
  int crf = 23;            // quality for x264 / AV1 encoders (lower = better)
  int keyframe_interval = 30;
};

/// Writes RGB frames to an MP4 (yuv420p), atomically: the file appears complete at finish().
class Writer {
 public:
  Writer(const std::string& path, int width, int height, const WriterOptions& options = {});
  ~Writer();  // without finish(): the partial file is removed
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  void add(const uint8_t* rgb);  // height x width x 3
  void finish();
  std::string codec() const;     // the encoder used
  int64_t frames() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace egowam::io::video
