#pragma once
// The aligned action channel (paper Sec. 3.1): action chunks and proprioception of one
// episode, expressed in the ego-camera frame at the current frame t.
//
// Frames. Every pose is re-expressed as T_cam_t^-1 * T_world_ee(s): the end-effector (robot)
// or hand (human) pose at time s in the ego camera frame at time t. The robot's camera is
// static; a human's is the instantaneous head frame, which factors out head motion. Note the
// camera is always taken at t, never at s.
//
// Time grid. A chunk at frame t has k steps at times
//     s_i = t_ns[t] + (i / k) * horizon,   i = 1 .. k
// spanning (0, horizon] after t (the paper's i = 1..k; the current pose is the proprio, not
// part of the chunk). Poses at s_i are interpolated in time from the episode's timestamps
// (slerp for rotations, linear for positions and grippers), so episodes recorded at 30 and
// 15 fps give the same chunk for the same motion. Frame t is valid when
// t_ns[t] + horizon <= t_ns.back(); the valid frames are 0 .. num_valid_frames - 1.
//
// Layout of one step (and of the proprio vector), float32:
//   ypr   (14-D): [left xyz(3), left yaw pitch roll(3), left gripper,
//                  right xyz(3), right yaw pitch roll(3), right gripper]
//   rot6d (20-D): [left xyz(3), left rot6d(6), left gripper,
//                  right xyz(3), right rot6d(6), right gripper]
// Positions in metres (camera frame at t), angles in radians with R = Rz(yaw) Ry(pitch) Rx(roll)
// (geometry/rotation.h), each angle unwrapped along the chunk (step 1 in (-pi, pi], later steps
// within pi of the previous one). rot6d is the first two columns of R (geometry/rotation.h).
// Grippers: 0 open, 1 closed.
#include <cstdint>
#include <string>
#include <vector>

#include "egowam/geometry/se3.h"
#include "egowam/io/episode.h"

namespace egowam {
class Config;
}

namespace egowam::data {

/// Rotation representation of the action vector.
enum class RotationRep { kYpr, kRot6d };

/// "ypr" or "rot6d"; throws naming `context` and the value otherwise.
RotationRep parse_rotation_rep(const std::string& name, const std::string& context = "data.rotation");
std::string to_string(RotationRep rep);
/// `data.rotation` of a config (default ypr); errors name the config file and the key.
RotationRep rotation_rep_from_config(const Config& config);
/// Values per arm for the rotation: 3 (ypr) or 6 (rot6d).
int rotation_dims(RotationRep rep);
/// Values per step for both arms: 14 (ypr) or 20 (rot6d).
int step_dims(RotationRep rep);

/// How chunks are cut for one embodiment.
struct ChunkSpec {
  /// Length of the chunk in seconds after the current frame. Default: 1.0 (human).
  double horizon_s = 1.0;
  /// Number of steps. Default: 100 (paper).
  int k = 100;
  /// Rotation representation. Default: ypr (14-D).
  RotationRep rotation = RotationRep::kYpr;

  int dims() const { return step_dims(rotation); }
  int64_t horizon_ns() const;
  /// data.horizon_s.<embodiment> (built-in defaults: human 1.0, robot 1.5; any other
  /// embodiment must be named in the config), data.chunk_k, data.rotation.
  static ChunkSpec from_config(const Config& config, const std::string& embodiment);
};

/// The last frame a chunk at frame t spans: the first frame at or after t_ns[t] + horizon (the
/// last frame of the episode when none is).
int64_t chunk_last_frame(const std::vector<int64_t>& t_ns, int64_t t, int64_t horizon_ns);

/// True when arm `arm` (0 left, 1 right) is tracked at every frame t .. chunk_last_frame
/// (`tracked` [T, 2] as io/episode.h; empty: all tracked). A chunk whose arm is not is left out
/// of that arm's loss (train/loader) and of its normaliser statistics (data/stats).
bool arm_tracked_over_chunk(const std::vector<uint8_t>& tracked, const std::vector<int64_t>& t_ns, int64_t t,
                            int64_t horizon_ns, int arm);

/// The timestamps, camera and end-effector poses and grippers of one episode, validated once
/// (finite, orthonormal, strictly increasing time) so that chunks can be cut quickly.
class EpisodePoses {
 public:
  /// Validates `episode`; errors name `source` (usually the file), the key and the index,
  /// e.g. "ep.h5: pose/left/T_world_ee[17]: pose has a non-finite entry (NaN or inf)".
  EpisodePoses(const Episode& episode, const std::string& source);

  int64_t length() const { return static_cast<int64_t>(t_ns_.size()); }
  const std::string& source() const { return source_; }
  const std::string& embodiment() const { return embodiment_; }
  const std::vector<int64_t>& t_ns() const { return t_ns_; }
  /// Duration t_ns.back() - t_ns.front() in seconds.
  double duration_s() const;

  /// Number of frames t with t_ns[t] + horizon <= t_ns.back(); throws naming the episode,
  /// its duration and the horizon when there is none.
  int64_t num_valid_frames(const ChunkSpec& spec) const;

  /// Action chunk at frame t into `out` (spec.k * spec.dims() floats, [k, D] row-major).
  /// Throws when t is not a valid frame.
  void action_chunk(int64_t t, const ChunkSpec& spec, float* out) const;
  std::vector<float> action_chunk(int64_t t, const ChunkSpec& spec) const;  // [k, D]
  /// Proprioception at frame t into `out` (step_dims(rep) floats): current poses and grippers
  /// in the camera frame at t, laid out like one action step.
  void proprio(int64_t t, RotationRep rep, float* out) const;
  std::vector<float> proprio(int64_t t, RotationRep rep) const;  // [D]

  /// Poses and grippers at an arbitrary time (clamped to the episode), interpolated.
  geo::SE3 T_world_ee_left_at(int64_t time_ns) const;
  geo::SE3 T_world_ee_right_at(int64_t time_ns) const;
  const geo::SE3& T_world_cam(int64_t t) const { return T_world_cam_[t]; }

 private:
  // Bracketing frame j and weight alpha in [0, 1] of `time_ns` (j + 1 is used when alpha > 0).
  void locate(int64_t time_ns, int64_t& j, double& alpha) const;

  std::string source_, embodiment_;
  std::vector<int64_t> t_ns_;                 // [T]
  std::vector<geo::SE3> T_world_cam_;         // [T] ego camera
  std::vector<geo::SE3> T_world_ee_left_;     // [T]
  std::vector<geo::SE3> T_world_ee_right_;    // [T]
  std::vector<float> gripper_;                // [T, 2]
};

/// One decoded step of an action or proprio vector.
struct ArmsTarget {
  geo::SE3 T_cam_ee_left, T_cam_ee_right;  // camera frame at t
  double gripper_left = 0, gripper_right = 0;
};

/// Writes one step (step_dims(rep) floats) from poses in the camera frame at t. Angles are
/// unwrapped against `previous_ypr_left/right` when given (the previous step), else in (-pi, pi].
void encode_step(const ArmsTarget& target, RotationRep rep, float* out,
                 const Eigen::Vector3d* previous_ypr_left = nullptr,
                 const Eigen::Vector3d* previous_ypr_right = nullptr);
/// The inverse of encode_step (rot6d via Gram-Schmidt); `context` names the source in errors.
ArmsTarget decode_step(const float* step, RotationRep rep, const std::string& context = "action step");

}  // namespace egowam::data
