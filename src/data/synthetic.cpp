// Synthetic episodes (not the simulator): see include/egowam/data/synthetic.h.
#include "egowam/data/synthetic.h"

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/geometry/interpolate.h"
#include "egowam/geometry/se3.h"
#include "data/synthetic_scene.h"

namespace egowam::data {
namespace {

using synthetic::Frame;
using synthetic::Marker;
using synthetic::Rng;
using synthetic::Scene;
using synthetic::Sphere;
using synthetic::kSegLeftEe;
using synthetic::kSegRightEe;
using synthetic::make_scene;
using synthetic::render;

constexpr double kPi = 3.14159265358979323846;



// Camera looking from `eye` at `target`, OpenCV frame (x right, y down, z forward), world z up.
Pose look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Vector3d y = z.cross(x);
  Pose T_world_cam = Pose::Identity();
  T_world_cam.block<3, 1>(0, 0) = x;
  T_world_cam.block<3, 1>(0, 1) = y;
  T_world_cam.block<3, 1>(0, 2) = z;
  T_world_cam.block<3, 1>(0, 3) = eye;
  return T_world_cam;
}

Pose make_pose(const Eigen::Quaterniond& q, const Eigen::Vector3d& p) {
  Pose T = Pose::Identity();
  T.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix();
  T.topRightCorner<3, 1>() = p;
  return T;
}

Eigen::Matrix3d intrinsics(int height, int width, double focal_scale) {
  Eigen::Matrix3d K;
  K << focal_scale * width, 0, width / 2.0, 0, focal_scale * width, height / 2.0, 0, 0, 1;
  return K;
}

// Smooth trajectory through random waypoints: minimum-jerk position, slerped rotation and a
// smoothed gripper value.
struct Waypoint {
  double time_s;
  Eigen::Vector3d p;
  Eigen::Quaterniond q;
  double grip;
};

struct ArmTrack {
  PoseList T_world_ee;       // [T]
  std::vector<float> grip;   // [T]
};

ArmTrack arm_trajectory(Rng& rng, int length, double fps, double segment_s, const Eigen::Vector3d& lo,
                        const Eigen::Vector3d& hi, const Eigen::Quaterniond& q_base, double yaw_range,
                        double tilt_range) {
  auto random_waypoint = [&](double time_s) {
    Eigen::Vector3d p(rng.uniform(lo.x(), hi.x()), rng.uniform(lo.y(), hi.y()), rng.uniform(lo.z(), hi.z()));
    Eigen::Quaterniond q = q_base * Eigen::AngleAxisd(rng.uniform(-yaw_range, yaw_range), Eigen::Vector3d::UnitZ()) *
                           Eigen::AngleAxisd(rng.uniform(-tilt_range, tilt_range), Eigen::Vector3d::UnitY()) *
                           Eigen::AngleAxisd(rng.uniform(-tilt_range, tilt_range), Eigen::Vector3d::UnitX());
    return Waypoint{time_s, p, q, rng.coin() ? 1.0 : 0.0};
  };
  const double duration_s = length / fps;
  std::vector<Waypoint> waypoints = {random_waypoint(0.0)};
  while (waypoints.back().time_s < duration_s)
    waypoints.push_back(random_waypoint(waypoints.back().time_s + segment_s * rng.uniform(0.7, 1.3)));

  ArmTrack track;
  size_t seg = 0;
  for (int t = 0; t < length; ++t) {
    double time_s = t / fps;
    while (seg + 2 < waypoints.size() && waypoints[seg + 1].time_s <= time_s) ++seg;
    const Waypoint& a = waypoints[seg];
    const Waypoint& b = waypoints[seg + 1];
    double s = geo::min_jerk((time_s - a.time_s) / (b.time_s - a.time_s));
    Eigen::Vector3d p = (1 - s) * a.p + s * b.p;
    track.T_world_ee.push_back(make_pose(a.q.slerp(s, b.q), p));
    track.grip.push_back(static_cast<float>((1 - s) * a.grip + s * b.grip));
  }
  return track;
}

// Smooth scalar: a few random sinusoids, zero mean.
struct Wobble {
  double amp[2], freq[2], phase[2];
  Wobble(Rng& rng, double amplitude, double f_lo, double f_hi) {
    for (int i = 0; i < 2; ++i) {
      amp[i] = amplitude * rng.uniform(0.3, 0.7);
      freq[i] = rng.uniform(f_lo, f_hi);
      phase[i] = rng.uniform(0, 2 * kPi);
    }
  }
  double operator()(double time_s) const {
    return amp[0] * std::sin(2 * kPi * freq[0] * time_s + phase[0]) +
           amp[1] * std::sin(2 * kPi * freq[1] * time_s + phase[1]);
  }
};

void append(std::vector<uint8_t>& out, const cv::Mat& m) { out.insert(out.end(), m.datastart, m.dataend); }
void append(std::vector<float>& out, const cv::Mat& m) {
  out.insert(out.end(), reinterpret_cast<const float*>(m.datastart), reinterpret_cast<const float*>(m.dataend));
}
void append(std::vector<int32_t>& out, const cv::Mat& m) {
  out.insert(out.end(), reinterpret_cast<const int32_t*>(m.datastart), reinterpret_cast<const int32_t*>(m.dataend));
}

}  // namespace

SyntheticOptions SyntheticOptions::from_config(const Config& config) {
  SyntheticOptions o;
  o.length = config.get<int>("synthetic.length", o.length);
  o.fps_robot = config.get<double>("synthetic.fps_robot", o.fps_robot);
  o.fps_human = config.get<double>("synthetic.fps_human", o.fps_human);
  o.height = config.get<int>("synthetic.height", o.height);
  o.width = config.get<int>("synthetic.width", o.width);
  o.wrist_cameras = config.get<bool>("synthetic.wrist_cameras", o.wrist_cameras);
  o.depth = config.get<bool>("synthetic.depth", o.depth);
  o.segmentation = config.get<bool>("synthetic.segmentation", o.segmentation);
  o.num_tracks = config.get<int>("synthetic.num_tracks", o.num_tracks);
  o.segment_s_robot = config.get<double>("synthetic.segment_s_robot", o.segment_s_robot);
  o.segment_s_human = config.get<double>("synthetic.segment_s_human", o.segment_s_human);
  o.task = config.get<std::string>("synthetic.task", o.task);
  return o;
}

Episode make_synthetic_episode(const std::string& embodiment, uint64_t seed, const SyntheticOptions& options) {
  const bool human = embodiment == "human";
  if (!human && embodiment != "robot")
    fail("synthetic generator: embodiment '", embodiment, "' is not supported (robot or human)");
  if (options.length < 2) fail("synthetic generator: length = ", options.length, ", expected >= 2");
  if (options.height < 8 || options.width < 8)
    fail("synthetic generator: image size ", options.height, "x", options.width, ", expected >= 8x8");
  if (options.num_tracks < 0) fail("synthetic generator: num_tracks = ", options.num_tracks);

  Rng rng(derive_seed(seed, "synthetic/" + embodiment));
  const int T = options.length;
  const int H = options.height, W = options.width;
  const double fps = human ? options.fps_human : options.fps_robot;
  if (!(fps > 0)) fail("synthetic generator: fps = ", fps, ", expected > 0");

  Episode ep;
  ep.meta.embodiment = embodiment;
  ep.meta.task = options.task;
  ep.meta.scene = "synthetic_table";
  ep.meta.fps = fps;
  ep.meta.success = 1;
  ep.meta.seed = static_cast<int64_t>(seed & 0x7FFFFFFFFFFFFFFFULL);
  ep.meta.source = "synthetic";
  for (int t = 0; t < T; ++t) ep.t_ns.push_back(static_cast<int64_t>(std::llround(t * 1e9 / fps)));

  Scene scene = make_scene(rng);

  // End effectors (robot) or hands (human): pointing down at the table, moving between waypoints.
  const Eigen::Quaterniond q_down(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()));
  const double segment_s = human ? options.segment_s_human : options.segment_s_robot;
  const double yaw = human ? 1.2 : 0.8, tilt = human ? 0.6 : 0.3;
  ArmTrack left = arm_trajectory(rng, T, fps, segment_s, {-0.35, -0.1, 0.03}, {-0.03, 0.25, 0.25}, q_down, yaw, tilt);
  ArmTrack right = arm_trajectory(rng, T, fps, segment_s, {0.03, -0.1, 0.03}, {0.35, 0.25, 0.25}, q_down, yaw, tilt);
  ep.T_world_ee_left = left.T_world_ee;
  ep.T_world_ee_right = right.T_world_ee;
  for (int t = 0; t < T; ++t) {
    ep.gripper.push_back(left.grip[t]);
    ep.gripper.push_back(right.grip[t]);
  }

  // Ego camera: static at head height for the robot; a moving head for a human.
  CameraStream ego;
  ego.height = H;
  ego.width = W;
  ego.K = intrinsics(H, W, 0.9);
  const Eigen::Vector3d eye(0.0, -0.4, 0.55), target(0.0, 0.08, 0.0);
  const Pose T_world_cam0 = look_at(eye, target);
  if (human) {
    Wobble x(rng, 0.06, 0.1, 0.4), y(rng, 0.04, 0.1, 0.4), z(rng, 0.03, 0.1, 0.4);
    Wobble yaw_w(rng, 0.35, 0.1, 0.5), pitch_w(rng, 0.2, 0.1, 0.5), roll_w(rng, 0.08, 0.1, 0.5);
    for (int t = 0; t < T; ++t) {
      double s = t / fps;
      Pose T_world_cam = T_world_cam0;
      // Head rotation about the camera's own axes (yaw about y-down, pitch about x, roll about z).
      Eigen::Matrix3d R_offset = (Eigen::AngleAxisd(yaw_w(s), Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(pitch_w(s), Eigen::Vector3d::UnitX()) *
                                  Eigen::AngleAxisd(roll_w(s), Eigen::Vector3d::UnitZ()))
                                     .toRotationMatrix();
      T_world_cam.topLeftCorner<3, 3>() = T_world_cam0.topLeftCorner<3, 3>() * R_offset;
      T_world_cam.topRightCorner<3, 1>() = eye + Eigen::Vector3d(x(s), y(s), z(s));
      ego.T_world_cam.push_back(T_world_cam);
    }
  } else {
    ego.T_world_cam.assign(T, T_world_cam0);
  }

  // Wrist cameras ride on the end effectors, behind and above the tool point, looking along it.
  const bool wrists = !human && options.wrist_cameras;
  CameraStream wrist[2];
  Pose T_ee_cam = Pose::Identity();
  T_ee_cam.topRightCorner<3, 1>() = Eigen::Vector3d(0.0, 0.05, -0.08);
  for (auto& cam : wrist) {
    cam.height = H;
    cam.width = W;
    cam.K = intrinsics(H, W, 0.6);
  }

  const bool extras_depth = options.depth, extras_seg = options.segmentation;
  for (int t = 0; t < T; ++t) {
    std::vector<Marker> markers = {{ep.T_world_ee_left[t], left.grip[t], kSegLeftEe, human},
                                   {ep.T_world_ee_right[t], right.grip[t], kSegRightEe, human}};
    Frame f = render(scene, markers, ego.T_world_cam[t], ego.K, H, W);
    append(ego.rgb, f.rgb);
    if (extras_depth) append(ego.depth, f.depth);
    if (extras_seg) append(ego.segmentation, f.seg);
    if (wrists) {
      for (int side = 0; side < 2; ++side) {
        const Pose& T_world_ee = side == 0 ? ep.T_world_ee_left[t] : ep.T_world_ee_right[t];
        Pose T_world_wrist = T_world_ee * T_ee_cam;
        wrist[side].T_world_cam.push_back(T_world_wrist);
        Frame wf = render(scene, markers, T_world_wrist, wrist[side].K, H, W, side == 0 ? kSegLeftEe : kSegRightEe);
        append(wrist[side].rgb, wf.rgb);
        if (extras_depth) append(wrist[side].depth, wf.depth);
        if (extras_seg) append(wrist[side].segmentation, wf.seg);
      }
    }
  }
  ep.cameras["ego"] = std::move(ego);
  if (wrists) {
    ep.cameras["wrist_left"] = std::move(wrist[0]);
    ep.cameras["wrist_right"] = std::move(wrist[1]);
  }

  // Joints (robot): per arm 6 joints + gripper, smooth but not kinematically tied to the poses.
  if (!human) {
    ep.num_joints = 14;
    std::vector<Wobble> joints;
    for (int j = 0; j < 12; ++j) joints.emplace_back(rng, 0.8, 0.1, 0.6);
    std::vector<double> offsets;
    for (int j = 0; j < 12; ++j) offsets.push_back(rng.uniform(-0.5, 0.5));
    for (int t = 0; t < T; ++t) {
      for (int side = 0; side < 2; ++side) {
        for (int j = 0; j < 6; ++j) ep.joints_q.push_back(offsets[side * 6 + j] + joints[side * 6 + j](t / fps));
        ep.joints_q.push_back(side == 0 ? left.grip[t] : right.grip[t]);
      }
    }
  }

  // Tracks: points on the table and objects (static) and on the end effectors (moving).
  if (options.num_tracks > 0) {
    Tracks tracks;
    const int N = options.num_tracks;
    tracks.num_points = N;
    tracks.query_t.assign(N, 0);
    struct Anchor {
      int kind;  // 0 static world point, 1 left ee, 2 right ee
      Eigen::Vector3d p;
    };
    std::vector<Anchor> anchors;
    for (int n = 0; n < N; ++n) {
      double pick = rng.uniform();
      if (pick < 0.2) {
        anchors.push_back({1 + static_cast<int>(rng.next() % 2),
                           Eigen::Vector3d(rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), rng.uniform(0, 0.03))});
      } else if (pick < 0.5 && !scene.objects.empty()) {
        const Sphere& s = scene.objects[rng.next() % scene.objects.size()];
        Eigen::Vector3d dir(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0, 1));
        anchors.push_back({0, s.c_world + s.radius * dir.normalized()});
      } else {
        anchors.push_back({0, Eigen::Vector3d(rng.uniform(-0.4, 0.4), rng.uniform(-0.2, 0.3), 0.0)});
      }
    }
    const CameraStream& cam = ep.cameras.at("ego");
    for (int t = 0; t < T; ++t) {
      const Pose T_cam_world = geo::inverse_rigid(cam.T_world_cam[t]);
      for (const Anchor& a : anchors) {
        Eigen::Vector3d p_world = a.p;
        if (a.kind == 1) p_world = (ep.T_world_ee_left[t] * a.p.homogeneous()).head<3>();
        if (a.kind == 2) p_world = (ep.T_world_ee_right[t] * a.p.homogeneous()).head<3>();
        for (int k = 0; k < 3; ++k) tracks.xyz_world.push_back(static_cast<float>(p_world[k]));
        Eigen::Vector3d p_cam = (T_cam_world * p_world.homogeneous()).head<3>();
        bool visible = false;
        if (p_cam.z() > 0.05) {
          Eigen::Vector3d uv = cam.K * p_cam;
          double u = uv.x() / uv.z(), v = uv.y() / uv.z();
          visible = u >= 0 && u < W && v >= 0 && v < H;
        }
        tracks.visible.push_back(visible ? 1 : 0);
      }
    }
    ep.tracks = std::move(tracks);
  }
  return ep;
}

std::vector<io::EpisodeEntry> write_synthetic_dataset(const std::string& dir, int robot_episodes, int human_episodes,
                                                  uint64_t seed, const SyntheticOptions& options, bool overwrite,
                                                  double val_fraction) {
  if (robot_episodes < 0 || human_episodes < 0)
    fail("synthetic dataset: episode counts must be >= 0 (robot ", robot_episodes, ", human ", human_episodes, ")");
  io::DatasetWriterOptions writer_options;
  writer_options.source = "synthetic";
  writer_options.overwrite = overwrite;
  io::DatasetWriter writer(dir, writer_options);
  Progress progress("synthetic episodes", robot_episodes + human_episodes, "ep");
  for (const auto& [embodiment, count] : {std::pair<std::string, int>{"robot", robot_episodes},
                                         std::pair<std::string, int>{"human", human_episodes}}) {
    const int n_train = count - static_cast<int>(std::lround(count * val_fraction));
    for (int i = 0; i < count; ++i) {
      uint64_t episode_seed = derive_seed(seed, "synthetic/" + embodiment + "/" + std::to_string(i));
      Episode ep = make_synthetic_episode(embodiment, episode_seed, options);
      writer.add(ep, i < n_train ? "train" : "val");
      progress.tick(1, embodiment);
    }
  }
  progress.finish();
  writer.finish();
  return writer.entries();
}

}  // namespace egowam::data
