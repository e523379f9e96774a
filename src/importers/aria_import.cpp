#include "egowam/importers/aria_import.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/io/import/aria_mps.h"
#include "egowam/importers/episode_batch.h"
#include "egowam/io/import/fisheye.h"
#include "egowam/io/import/frames.h"

namespace egowam::importers {

using namespace io;  // the episode store and dataset folders it writes
using namespace io::import;  // the formats it reads


AriaImportOptions AriaImportOptions::from_config(const Config& config) {
  AriaImportOptions o;
  const Config c = config.sub("import.aria");
  o.camera_label = c.get<std::string>("camera_label", o.camera_label);
  o.width = c.get<int>("width", o.width);
  o.height = c.get<int>("height", o.height);
  o.undistort = c.get<bool>("undistort", o.undistort);
  o.pinhole_focal_px = c.get<double>("pinhole_focal_px", o.pinhole_focal_px);
  o.calibration_width = c.get<int>("calibration_width", o.calibration_width);
  o.pinhole_K = c.get<std::vector<double>>("pinhole_K", o.pinhole_K);
  o.episode_length_s = c.get<double>("episode_length_s", o.episode_length_s);
  o.min_episode_s = c.get<double>("min_episode_s", o.min_episode_s);
  o.trajectory_max_gap_s = c.get<double>("trajectory_max_gap_s", o.trajectory_max_gap_s);
  o.frames_without_pose = c.get<std::string>("frames_without_pose", o.frames_without_pose);
  o.hands.frame = c.get<std::string>("hand_frame", o.hands.frame);
  o.hands.origin = c.get<std::string>("hand_origin", o.hands.origin);
  o.hands.grasp_depth_m = c.get<double>("grasp_depth_m", o.hands.grasp_depth_m);
  o.hands.max_gap_s = c.get<double>("max_hand_gap_s", o.hands.max_gap_s);
  o.hands.stale_tolerance_m = c.get<double>("stale_tolerance_m", o.hands.stale_tolerance_m);
  o.hands.grip_closed_m = c.get<double>("grip_closed_m", o.hands.grip_closed_m);
  o.hands.grip_open_m = c.get<double>("grip_open_m", o.hands.grip_open_m);
  o.compression = c.get<int>("compression", o.compression);
  return o;
}

std::string AriaImportSummary::to_string() const {
  std::ostringstream s;
  s << "frames: " << frames << " found, " << frames_written << " written in " << episodes.size() << " episodes at "
    << fps << " fps\n";
  s << "frames not written: " << frames_without_pose << " without device pose, " << frames_hand_masked
    << " with a masked hand, " << frames_short_run << " in runs shorter than min_episode_s\n";
  s << "hand tracking: " << hand_file << (grip_from_landmarks ? " (grip from landmarks)" : " (no landmarks: grip 0)")
    << "\n";
  for (int k = 0; k < 2; ++k) {
    const HandCounts& c = k == 0 ? left : right;
    s << (k == 0 ? "  left:  " : "  right: ") << c.samples << " samples, " << c.missing << " missing, " << c.stale
      << " stale; frames " << c.frames_exact << " exact, " << c.frames_interpolated << " interpolated, "
      << c.frames_gap_filled << " gap-filled, " << c.frames_masked << " masked\n";
  }
  for (const auto& e : episodes) s << "  " << e << "\n";
  return s.str();
}

namespace {

void validate(const AriaImportOptions& o) {
  if (o.mps_dir.empty()) fail_usage("import-aria: --mps is required");
  if (o.frames.empty()) fail_usage("import-aria: --frames is required");
  if (o.out.empty()) fail_usage("import-aria: --out is required");
  if (o.width <= 0 || o.height <= 0)
    fail("import.aria.width/height = ", o.width, "x", o.height, ", expected positive sizes");
  if (!(o.episode_length_s > 0)) fail("import.aria.episode_length_s = ", o.episode_length_s, ", expected > 0");
  if (!(o.min_episode_s >= 0)) fail("import.aria.min_episode_s = ", o.min_episode_s, ", expected >= 0");
  if (!(o.trajectory_max_gap_s > 0))
    fail("import.aria.trajectory_max_gap_s = ", o.trajectory_max_gap_s, ", expected > 0");
  if (o.frames_without_pose != "error" && o.frames_without_pose != "drop")
    fail("import.aria.frames_without_pose = '", o.frames_without_pose, "', expected 'error' or 'drop'");
  if (!o.undistort && o.pinhole_K.size() != 4)
    fail("import.aria.pinhole_K has ", o.pinhole_K.size(),
         " values; with undistort = false it must give the frames' [fx, fy, cx, cy]");
}

// Image pipeline of one recording: fisheye -> pinhole (or plain resize), BGR -> RGB.
struct ImagePipeline {
  int out_w = 0, out_h = 0;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  bool undistort = false;
  double prescale = 1.0;  // source resized by this before remapping (antialiasing)
  cv::Mat map_x, map_y;

  void setup(const AriaImportOptions& o, const CameraCalibration& calib, const std::string& calib_file, int src_w,
             int src_h) {
    out_w = o.width;
    out_h = o.height;
    undistort = o.undistort;
    if (!undistort) {
      const double sx = static_cast<double>(out_w) / src_w, sy = static_cast<double>(out_h) / src_h;
      K << o.pinhole_K[0] * sx, 0, (o.pinhole_K[2] + 0.5) * sx - 0.5, 0, o.pinhole_K[1] * sy,
          (o.pinhole_K[3] + 0.5) * sy - 0.5, 0, 0, 1;
      return;
    }
    const std::string ctx = calib_file + ": line " + std::to_string(calib.line) + ", camera '" + calib.label + "'";
    if (calib.model != "FisheyeRadTanThinPrism")
      fail(ctx, ": projection '", calib.model,
           "' is not FisheyeRadTanThinPrism (set import.aria.undistort=false and pinhole_K for pinhole frames)");
    FisheyeRadTanThinPrism cam = FisheyeRadTanThinPrism::from_params(calib.params, ctx);
    const int calib_w = o.calibration_width > 0 ? o.calibration_width : src_w;
    cam = cam.scaled(static_cast<double>(src_w) / calib_w);
    const double f_out = o.pinhole_focal_px > 0 ? o.pinhole_focal_px : cam.f * out_w / src_w;
    K = centred_pinhole(f_out, out_w, out_h);
    // Sample the source near 1:1 at the image centre: shrink it first when the output is coarser.
    prescale = std::min(1.0, f_out / cam.f * 1.5);
    build_undistort_maps(cam.scaled(prescale), K, out_w, out_h, map_x, map_y);
  }

  void apply(const cv::Mat& bgr, uint8_t* rgb_out) const {
    cv::Mat src = bgr, out;
    if (undistort) {
      if (prescale < 1.0) {
        const cv::Size size(std::max(1, static_cast<int>(std::lround(bgr.cols * prescale))),
                            std::max(1, static_cast<int>(std::lround(bgr.rows * prescale))));
        cv::resize(bgr, src, size, 0, 0, cv::INTER_AREA);
      }
      cv::remap(src, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0, 0, 0));
    } else if (bgr.cols != out_w || bgr.rows != out_h) {
      cv::resize(bgr, out, cv::Size(out_w, out_h), 0, 0, cv::INTER_AREA);
    } else {
      out = bgr;
    }
    cv::Mat rgb(out_h, out_w, CV_8UC3, rgb_out);
    cv::cvtColor(out, rgb, cv::COLOR_BGR2RGB);
  }
};

}  // namespace

AriaImportSummary import_aria(const AriaImportOptions& o) {
  validate(o);
  AriaImportSummary summary;

  // Inputs.
  if (!fs::is_directory(o.mps_dir)) fail(o.mps_dir, ": not a folder (expected MPS outputs)");
  const std::string traj_file =
      find_mps_file(o.mps_dir, {"closed_loop_trajectory.csv"}, {"slam", "trajectory", "mps_slam"});
  if (traj_file.empty()) fail(o.mps_dir, ": no closed_loop_trajectory.csv (looked in the folder and slam/)");
  const std::string calib_file = find_mps_file(o.mps_dir, {"online_calibration.jsonl"}, {"slam", "mps_slam"});
  if (calib_file.empty()) fail(o.mps_dir, ": no online_calibration.jsonl (looked in the folder and slam/)");
  const PoseTrack T_world_device = read_mps_trajectory(traj_file);
  const CalibrationSeries calib = read_online_calibration(calib_file, o.camera_label);
  const HandTracking hands = read_mps_hands(o.mps_dir);
  summary.hand_file = hands.source;
  summary.grip_from_landmarks = hands.has_landmarks;
  FrameSource frames = FrameSource::open(o.frames, o.timestamps);
  summary.frames = static_cast<int64_t>(frames.size());

  // Camera pose per frame; frames without a device pose are an error (or dropped).
  const int64_t traj_gap_ns = static_cast<int64_t>(std::llround(o.trajectory_max_gap_s * 1e9));
  std::vector<size_t> kept;          // frame indices with a pose
  std::vector<int64_t> kept_t_ns;
  std::vector<geo::SE3> T_world_cam;
  for (size_t i = 0; i < frames.size(); ++i) {
    const int64_t t = frames.t_ns()[i];
    const auto T_wd = T_world_device.at(t, traj_gap_ns);
    if (!T_wd) {
      if (o.frames_without_pose == "drop") {
        ++summary.frames_without_pose;
        continue;
      }
      fail(frames.name(i), ": frame at ", t, " ns has no device pose in ", traj_file, " (trajectory covers ",
           T_world_device.t_ns.front(), "..", T_world_device.t_ns.back(), " ns, holes > ", o.trajectory_max_gap_s,
           " s have none; import.aria.frames_without_pose=drop skips such frames)");
    }
    kept.push_back(i);
    kept_t_ns.push_back(t);
    T_world_cam.push_back(*T_wd * calib.nearest(t).T_device_camera);
  }
  if (kept.empty()) fail(o.frames, ": no frame has a device pose in ", traj_file);

  // Frame rate from the median frame interval.
  std::vector<int64_t> dt;
  for (size_t i = 1; i < kept_t_ns.size(); ++i) dt.push_back(kept_t_ns[i] - kept_t_ns[i - 1]);
  if (dt.empty()) fail(o.frames, ": one frame only; an episode needs a frame rate");
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  summary.fps = 1e9 / static_cast<double>(dt[dt.size() / 2]);

  // Hands at the frame times.
  const HandAtFrames left = resample_hand(hands, "left", T_world_device, kept_t_ns, o.hands, traj_gap_ns);
  const HandAtFrames right = resample_hand(hands, "right", T_world_device, kept_t_ns, o.hands, traj_gap_ns);
  summary.left = left.counts;
  summary.right = right.counts;

  // Runs of consecutive frames with both hands known, split into episodes.
  const int64_t ep_len = std::max<int64_t>(1, std::llround(o.episode_length_s * summary.fps));
  const int64_t min_len = std::max<int64_t>(2, std::llround(o.min_episode_s * summary.fps));
  std::vector<std::pair<size_t, size_t>> episodes;  // [begin, end) into kept
  size_t k = 0;
  while (k < kept.size()) {
    if (!left.valid[k] || !right.valid[k]) {
      ++summary.frames_hand_masked;
      ++k;
      continue;
    }
    size_t end = k;
    while (end < kept.size() && left.valid[end] && right.valid[end] &&
           (end == k || kept[end] == kept[end - 1] + 1))
      ++end;
    for (size_t b = k; b < end; b += ep_len) {
      const size_t e = std::min(end, b + static_cast<size_t>(ep_len));
      if (static_cast<int64_t>(e - b) < min_len) summary.frames_short_run += static_cast<int64_t>(e - b);
      else episodes.emplace_back(b, e);
    }
    k = end;
  }
  if (episodes.empty())
    fail(o.mps_dir, ": no episode to write: ", summary.frames_hand_masked, " of ", kept.size(),
         " frames have a masked hand and the rest form runs shorter than import.aria.min_episode_s = ",
         o.min_episode_s, " s (import.aria.max_hand_gap_s = ", o.hands.max_gap_s, " s)");

  // Images: one pipeline for the recording, set up from the first frame's size.
  for (const auto& input : {o.mps_dir, o.frames, o.timestamps}) fs::check_output_apart(o.out, input);
  EpisodeBatch batch(o.out, "aria", o.compression, o.overwrite);
  ImagePipeline images;
  bool images_ready = false;
  int src_w = 0, src_h = 0;
  int64_t total = 0;
  for (const auto& ep : episodes) total += static_cast<int64_t>(ep.second - ep.first);
  Progress progress("import-aria", total, "frame");
  for (size_t e = 0; e < episodes.size(); ++e) {
    const auto [b, end] = episodes[e];
    const size_t T = end - b;
    Episode ep;
    ep.meta.embodiment = "human";
    ep.meta.task = o.task;
    ep.meta.scene = o.scene;
    ep.meta.fps = summary.fps;
    ep.meta.source = "aria";
    CameraStream& cam = ep.cameras["ego"];
    cam.width = o.width;
    cam.height = o.height;
    cam.rgb.resize(T * o.width * o.height * 3);  // [T, H, W, 3]
    ep.gripper.resize(T * 2);                    // [T, 2] left, right
    for (size_t j = 0; j < T; ++j) {
      const size_t f = b + j;
      const size_t i = kept[f];
      cv::Mat bgr = frames.read(i);
      if (!images_ready) {
        src_w = bgr.cols;
        src_h = bgr.rows;
        images.setup(o, calib.nearest(kept_t_ns[f]), calib_file, src_w, src_h);
        images_ready = true;
      } else if (bgr.cols != src_w || bgr.rows != src_h) {
        fail(frames.name(i), ": image is ", bgr.cols, "x", bgr.rows, ", earlier frames are ", src_w, "x", src_h);
      }
      images.apply(bgr, cam.rgb.data() + j * o.width * o.height * 3);
      ep.t_ns.push_back(kept_t_ns[f]);
      cam.T_world_cam.push_back(T_world_cam[f].matrix());
      ep.T_world_ee_left.push_back(left.T_world_hand[f].matrix());
      ep.T_world_ee_right.push_back(right.T_world_hand[f].matrix());
      ep.gripper[2 * j] = left.grip[f];
      ep.gripper[2 * j + 1] = right.grip[f];
      // Episodes are runs where both hands are known (a masked hand ends an episode).
      ep.tracked.push_back(left.valid[f]);
      ep.tracked.push_back(right.valid[f]);
      progress.tick(1, "episode " + std::to_string(e + 1) + "/" + std::to_string(episodes.size()));
    }
    cam.K = images.K;
    summary.episodes.push_back(batch.add(ep));
    summary.frames_written += static_cast<int64_t>(T);
  }
  batch.commit();
  progress.finish();
  return summary;
}

}  // namespace egowam::importers
