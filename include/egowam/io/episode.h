#pragma once
// In-memory form of one episode in the egowam HDF5 layout (see DESIGN.md "Episode store").
// Poses are 4x4 homogeneous transforms named by frame: T_world_cam maps camera-frame
// points into the world frame. Images are row-major uint8 [T, H, W, 3], RGB order.
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace egowam {

using Pose = Eigen::Matrix4d;  // homogeneous SE(3); stored row-major [4,4] float64 in HDF5
using PoseList = std::vector<Pose, Eigen::aligned_allocator<Pose>>;

inline constexpr const char* kEpisodeFormat = "egowam-episode";
inline constexpr int kEpisodeVersion = 1;

/// The embodiment names an episode may carry: "robot", "human", and "relabel" (the study's
/// zero-gap control: robot episodes under another name, data/relabel.h).
inline const std::vector<std::string>& known_embodiments() {
  static const std::vector<std::string> names = {"robot", "human", "relabel"};
  return names;
}
/// Throws egowam::Error "<where> = '<name>', expected one of robot, human, relabel" unless
/// `name` is a known embodiment (src/io/episode_store.cpp).
void check_embodiment(const std::string& name, const std::string& where);

/// Root attributes of an episode file.
struct EpisodeMeta {
  std::string embodiment = "robot";  // one of known_embodiments()
  std::string task;
  std::string scene;
  double fps = 30.0;
  int success = -1;  // 1, 0, or -1 unknown
  int64_t seed = -1;
  std::string source;  // "sim", "aria", "robot-log", "synthetic", ...
  int version = kEpisodeVersion;
};

/// One camera stream: `camera/<name>/...`.
struct CameraStream {
  int height = 0, width = 0;
  std::vector<uint8_t> rgb;      // [T, H, W, 3]
  PoseList T_world_cam;          // [T] (ego only; wrist cameras may leave it empty)
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();  // pinhole intrinsics, undistorted
  std::vector<float> depth;      // optional [T, H, W], metres along the optical axis
  std::vector<int32_t> segmentation;  // optional [T, H, W], body/object id, -1 background
};

/// Optional 3D tracks: `tracks/...`.
struct Tracks {
  int num_points = 0;
  std::vector<float> xyz_world;   // [T, N, 3]
  std::vector<uint8_t> visible;   // [T, N]
  std::vector<int32_t> query_t;   // [N] frame at which each point was queried
  /// [N] what each point lies on (TrackPart), or empty where not recorded (imported tracks,
  /// episodes collected before it was).
  std::vector<uint8_t> part;
};

/// What a track point lies on: the static scene (table, floor), a task object that moves on
/// its own joints (cup, saucer, items, bag), or the agent's own body (arms, grippers, hands).
enum class TrackPart : uint8_t { kStatic = 0, kObject = 1, kAgent = 2 };

struct Episode {
  EpisodeMeta meta;
  std::vector<int64_t> t_ns;                   // [T]
  std::map<std::string, CameraStream> cameras;  // "ego" required; "wrist_left", "wrist_right"
  /// End-effector poses in the grasp frame of every embodiment (geometry/grasp_frame.h):
  /// origin where the gripper or hand closes on an object, x approach, y closing axis.
  PoseList T_world_ee_left, T_world_ee_right;   // [T]
  /// Commanded normalised closure, 0 = open ... 1 = closed, for every embodiment (robot: the
  /// gripper command; sim human: the finger closure command; Aria: from fingertip distance).
  std::vector<float> gripper;                   // [T, 2] (left, right)
  std::vector<uint8_t> tracked;  // [T, 2] (left, right): 1 = that arm/hand pose and gripper are meaningful at the frame; empty = all tracked
  int num_joints = 0;
  std::vector<double> joints_q;                 // [T, J] robot only
  std::optional<Tracks> tracks;

  int64_t length() const { return static_cast<int64_t>(t_ns.size()); }
};

}  // namespace egowam
