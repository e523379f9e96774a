#include "egowam/sim/replay.h"

#include <Eigen/Dense>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/io/episode_store.h"

namespace egowam::sim {
namespace {

cv::Mat view_of(const CameraStream& cam, int t, int size) {
  cv::Mat rgb(cam.height, cam.width, CV_8UC3,
              const_cast<uint8_t*>(cam.rgb.data()) + static_cast<size_t>(t) * cam.height * cam.width * 3);
  cv::Mat bgr, out;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  cv::resize(bgr, out, cv::Size(size * cam.width / cam.height, size), 0, 0, cv::INTER_NEAREST);
  return out;
}

// Pixel of world point p in the ego camera at frame t, scaled to the displayed view.
bool project(const CameraStream& cam, int t, const float* p, double scale, cv::Point2f& uv) {
  const Eigen::Matrix4d T_cam_world = cam.T_world_cam[t].inverse();
  const Eigen::Vector3d p_cam = T_cam_world.block<3, 3>(0, 0) * Eigen::Vector3d(p[0], p[1], p[2]) +
                                T_cam_world.block<3, 1>(0, 3);
  if (p_cam.z() <= 1e-3) return false;
  const Eigen::Vector3d h = cam.K * (p_cam / p_cam.z());
  uv = cv::Point2f(static_cast<float>(h.x() * scale), static_cast<float>(h.y() * scale));
  return true;
}

}  // namespace

void check_video_frames(const std::string& video, int64_t frames, const std::string& name) {
  cv::VideoCapture capture(video, cv::CAP_FFMPEG);
  check(capture.isOpened(), name, ": the video written cannot be read back (disk full?)");
  const auto have = static_cast<int64_t>(capture.get(cv::CAP_PROP_FRAME_COUNT));
  check(have == frames, name, ": the video written holds ", have, " of its ", frames, " frames (disk full?)");
}

void write_replay_video(const Episode& ep, const std::string& out_path, const ReplayOptions& o) {
  check(ep.cameras.count("ego"), "sim: replay: episode has no camera/ego");
  const CameraStream& ego = ep.cameras.at("ego");
  check(!ego.rgb.empty(), "sim: replay: episode has no camera/ego/rgb images");
  const std::string ext = std::filesystem::path(out_path).extension().string();
  int fourcc = 0;
  if (ext == ".mp4") fourcc = cv::VideoWriter::fourcc('m', 'p', '4', 'v');
  else if (ext == ".avi") fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
  else fail("sim: replay output ", out_path, " must end in .mp4 or .avi");
  std::vector<const CameraStream*> wrists;
  for (const char* name : {"wrist_left", "wrist_right"})
    if (ep.cameras.count(name) && !ep.cameras.at(name).rgb.empty()) wrists.push_back(&ep.cameras.at(name));
  const int T = static_cast<int>(ep.length());
  const double scale = static_cast<double>(o.view_size) / ego.height;
  cv::Mat first = view_of(ego, 0, o.view_size);
  const cv::Size frame_size(first.cols + static_cast<int>(wrists.size()) * o.view_size, o.view_size);

  fs::AtomicPath atomic(out_path);
  const std::string tmp_video = atomic.tmp() + ext;  // the container is chosen by extension
  {
    cv::VideoWriter writer(tmp_video, fourcc, ep.meta.fps, frame_size);
    check(writer.isOpened(), "sim: replay cannot open a video writer for ", out_path);
    for (int t = 0; t < T; ++t) {
      cv::Mat canvas(frame_size, CV_8UC3, cv::Scalar(0, 0, 0));
      cv::Mat view = view_of(ego, t, o.view_size);
      if (ep.tracks) {
        const Tracks& tr = *ep.tracks;
        for (int i = 0; i < tr.num_points; ++i) {
          if (tr.query_t[i] > t) continue;
          cv::Mat hue(1, 1, CV_8UC3, cv::Scalar(static_cast<int>(179.0 * i / tr.num_points), 220, 255)), bgr;
          cv::cvtColor(hue, bgr, cv::COLOR_HSV2BGR);
          const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
          const cv::Scalar colour(c[0], c[1], c[2]);
          cv::Point2f prev;
          bool have_prev = false;
          for (int s = std::max(tr.query_t[i], t - o.trail); s <= t; ++s) {
            const size_t k = static_cast<size_t>(s) * tr.num_points + i;
            cv::Point2f uv;
            const bool ok = tr.visible[k] && project(ego, s, &tr.xyz_world[3 * k], scale, uv);
            if (ok && have_prev) cv::line(view, prev, uv, colour, 1, cv::LINE_AA);
            have_prev = ok;
            prev = uv;
          }
          if (have_prev) cv::circle(view, prev, 2, colour, -1, cv::LINE_AA);
        }
      }
      view.copyTo(canvas(cv::Rect(0, 0, view.cols, view.rows)));
      for (size_t w = 0; w < wrists.size(); ++w) {
        cv::Mat wv = view_of(*wrists[w], t, o.view_size);
        wv.copyTo(canvas(cv::Rect(view.cols + static_cast<int>(w) * o.view_size, 0, wv.cols, wv.rows)));
      }
      writer.write(canvas);
    }
  }
  try {
    check_video_frames(tmp_video, T, out_path);
  } catch (const Error&) {
    std::error_code ignored;
    std::filesystem::remove(tmp_video, ignored);
    throw;
  }
  std::error_code ec;
  std::filesystem::rename(tmp_video, atomic.tmp(), ec);
  if (ec) {
    std::filesystem::remove(tmp_video, ec);
    fail("sim: replay could not write ", out_path);
  }
  atomic.commit();
}

std::string replay_episode(const std::string& episode_path, const std::string& out_path, const ReplayOptions& o) {
  const Episode ep = io::read_episode(episode_path);
  std::string out = out_path;
  if (out.empty()) out = std::filesystem::path(episode_path).replace_extension(".mp4").string();
  write_replay_video(ep, out, o);
  log_info("replay: ", ep.length(), " frames of ", episode_path, " -> ", out);
  return out;
}

}  // namespace egowam::sim
