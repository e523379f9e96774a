#include "egowam/data/action_chunk.h"

#include <algorithm>
#include <cmath>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/geometry/interpolate.h"
#include "egowam/geometry/rotation.h"

namespace egowam::data {

RotationRep parse_rotation_rep(const std::string& name, const std::string& context) {
  if (name == "ypr") return RotationRep::kYpr;
  if (name == "rot6d") return RotationRep::kRot6d;
  fail(context, " = '", name, "': expected 'ypr' (14-D) or 'rot6d' (20-D)");
}

RotationRep rotation_rep_from_config(const Config& config) {
  return parse_rotation_rep(config.get<std::string>("data.rotation", "ypr"), config.source() + ": data.rotation");
}

std::string to_string(RotationRep rep) { return rep == RotationRep::kYpr ? "ypr" : "rot6d"; }

int rotation_dims(RotationRep rep) { return rep == RotationRep::kYpr ? 3 : 6; }

int step_dims(RotationRep rep) { return 2 * (3 + rotation_dims(rep) + 1); }

int64_t ChunkSpec::horizon_ns() const { return std::llround(horizon_s * 1e9); }

int64_t chunk_last_frame(const std::vector<int64_t>& t_ns, int64_t t, int64_t horizon_ns) {
  auto it = std::lower_bound(t_ns.begin(), t_ns.end(), t_ns[static_cast<size_t>(t)] + horizon_ns);
  return std::min<int64_t>(it - t_ns.begin(), static_cast<int64_t>(t_ns.size()) - 1);
}

bool arm_tracked_over_chunk(const std::vector<uint8_t>& tracked, const std::vector<int64_t>& t_ns, int64_t t,
                            int64_t horizon_ns, int arm) {
  if (tracked.empty()) return true;
  const int64_t last = chunk_last_frame(t_ns, t, horizon_ns);
  for (int64_t f = t; f <= last; ++f)
    if (tracked[static_cast<size_t>(2 * f + arm)] == 0) return false;
  return true;
}

ChunkSpec ChunkSpec::from_config(const Config& config, const std::string& embodiment) {
  ChunkSpec spec;
  const std::string horizon_key = "data.horizon_s." + embodiment;
  if (config.has(horizon_key)) {
    spec.horizon_s = config.get<double>(horizon_key);
  } else if (embodiment == "human") {
    spec.horizon_s = 1.0;
  } else if (embodiment == "robot") {
    spec.horizon_s = 1.5;
  } else {
    fail(config.source(), ": no horizon for embodiment '", embodiment, "': set ", horizon_key);
  }
  if (!(spec.horizon_s > 0) || !std::isfinite(spec.horizon_s)) {
    fail(config.source(), ": ", horizon_key, " = ", spec.horizon_s, " must be a positive number of seconds");
  }
  spec.k = config.get<int>("data.chunk_k", spec.k);
  if (spec.k < 1) fail(config.source(), ": data.chunk_k = ", spec.k, " must be at least 1");
  spec.rotation = rotation_rep_from_config(config);
  return spec;
}

namespace {

// Writes one arm: xyz, rotation, gripper; returns the number of floats written.
int encode_arm(const geo::SE3& T_cam_ee, double gripper, RotationRep rep, const Eigen::Vector3d* previous_ypr,
               Eigen::Vector3d* ypr_out, float* out) {
  int n = 0;
  for (int c = 0; c < 3; ++c) out[n++] = static_cast<float>(T_cam_ee.t[c]);
  if (rep == RotationRep::kYpr) {
    Eigen::Vector3d ypr = geo::ypr_from_rotation(T_cam_ee.R);
    for (int c = 0; c < 3; ++c) {
      if (previous_ypr) ypr[c] = geo::unwrap_angle((*previous_ypr)[c], ypr[c]);
      out[n++] = static_cast<float>(ypr[c]);
    }
    if (ypr_out) *ypr_out = ypr;
  } else {
    const geo::Vector6d v = geo::rot6d_from_rotation(T_cam_ee.R);
    for (int c = 0; c < 6; ++c) out[n++] = static_cast<float>(v[c]);
  }
  out[n++] = static_cast<float>(gripper);
  return n;
}

int decode_arm(const float* in, RotationRep rep, const std::string& context, geo::SE3& T_cam_ee, double& gripper) {
  int n = 0;
  for (int c = 0; c < 3; ++c) T_cam_ee.t[c] = in[n++];
  if (rep == RotationRep::kYpr) {
    Eigen::Vector3d ypr;
    for (int c = 0; c < 3; ++c) ypr[c] = in[n++];
    T_cam_ee.R = geo::rotation_from_ypr(ypr);
  } else {
    geo::Vector6d v;
    for (int c = 0; c < 6; ++c) v[c] = in[n++];
    T_cam_ee.R = geo::rotation_from_rot6d(v, context);
  }
  gripper = in[n++];
  return n;
}

void encode_step_impl(const ArmsTarget& target, RotationRep rep, float* out, const Eigen::Vector3d* previous_ypr_left,
                      const Eigen::Vector3d* previous_ypr_right, Eigen::Vector3d* ypr_left_out,
                      Eigen::Vector3d* ypr_right_out) {
  const int n = encode_arm(target.T_cam_ee_left, target.gripper_left, rep, previous_ypr_left, ypr_left_out, out);
  encode_arm(target.T_cam_ee_right, target.gripper_right, rep, previous_ypr_right, ypr_right_out, out + n);
}

std::vector<geo::SE3> checked_poses(const PoseList& poses, int64_t length, const std::string& source,
                                    const std::string& key) {
  if (static_cast<int64_t>(poses.size()) != length) {
    fail(source, ": ", key, " has ", poses.size(), " poses, expected ", length, " (length of time/t_ns)");
  }
  std::vector<geo::SE3> out;
  out.reserve(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    out.push_back(geo::SE3::from_matrix(poses[i], source + ": " + key + "[" + std::to_string(i) + "]"));
  }
  return out;
}

}  // namespace

EpisodePoses::EpisodePoses(const Episode& episode, const std::string& source)
    : source_(source), embodiment_(episode.meta.embodiment), t_ns_(episode.t_ns) {
  const int64_t T = length();
  if (T == 0) fail(source, ": time/t_ns is empty");
  for (int64_t i = 1; i < T; ++i) {
    if (t_ns_[i] <= t_ns_[i - 1]) {
      fail(source, ": time/t_ns[", i, "] = ", t_ns_[i], " is not after time/t_ns[", i - 1, "] = ", t_ns_[i - 1]);
    }
  }
  const auto ego = episode.cameras.find("ego");
  if (ego == episode.cameras.end()) fail(source, ": camera/ego is missing");
  T_world_cam_ = checked_poses(ego->second.T_world_cam, T, source, "camera/ego/T_world_cam");
  T_world_ee_left_ = checked_poses(episode.T_world_ee_left, T, source, "pose/left/T_world_ee");
  T_world_ee_right_ = checked_poses(episode.T_world_ee_right, T, source, "pose/right/T_world_ee");
  gripper_ = episode.gripper;
  if (static_cast<int64_t>(gripper_.size()) != 2 * T) {
    fail(source, ": gripper has ", gripper_.size(), " values, expected [", T, ", 2]");
  }
  for (size_t i = 0; i < gripper_.size(); ++i) {
    if (!std::isfinite(gripper_[i])) fail(source, ": gripper[", i / 2, "][", i % 2, "] = ", gripper_[i], " is not finite");
  }
}

double EpisodePoses::duration_s() const { return static_cast<double>(t_ns_.back() - t_ns_.front()) * 1e-9; }

int64_t EpisodePoses::num_valid_frames(const ChunkSpec& spec) const {
  const int64_t last_start = t_ns_.back() - spec.horizon_ns();
  const int64_t n = std::upper_bound(t_ns_.begin(), t_ns_.end(), last_start) - t_ns_.begin();
  if (n == 0) {
    fail(source_, ": episode (", embodiment_, ") lasts ", duration_s(), " s, shorter than the horizon ", spec.horizon_s,
         " s: no frame has a full action chunk");
  }
  return n;
}

void EpisodePoses::locate(int64_t time_ns, int64_t& j, double& alpha) const {
  if (time_ns <= t_ns_.front()) {
    j = 0;
    alpha = 0;
    return;
  }
  if (time_ns >= t_ns_.back()) {
    j = length() - 1;
    alpha = 0;
    return;
  }
  j = (std::upper_bound(t_ns_.begin(), t_ns_.end(), time_ns) - t_ns_.begin()) - 1;
  alpha = static_cast<double>(time_ns - t_ns_[j]) / static_cast<double>(t_ns_[j + 1] - t_ns_[j]);
}

geo::SE3 EpisodePoses::T_world_ee_left_at(int64_t time_ns) const {
  int64_t j;
  double alpha;
  locate(time_ns, j, alpha);
  return alpha == 0 ? T_world_ee_left_[j] : geo::interpolate(T_world_ee_left_[j], T_world_ee_left_[j + 1], alpha);
}

geo::SE3 EpisodePoses::T_world_ee_right_at(int64_t time_ns) const {
  int64_t j;
  double alpha;
  locate(time_ns, j, alpha);
  return alpha == 0 ? T_world_ee_right_[j] : geo::interpolate(T_world_ee_right_[j], T_world_ee_right_[j + 1], alpha);
}

void EpisodePoses::action_chunk(int64_t t, const ChunkSpec& spec, float* out) const {
  const int64_t valid = num_valid_frames(spec);
  if (t < 0 || t >= valid) {
    fail(source_, ": frame ", t, " has no full action chunk (valid frames 0..", valid - 1, " for horizon ",
         spec.horizon_s, " s)");
  }
  const geo::SE3 T_cam_world = T_world_cam_[t].inverse();
  const int D = spec.dims();
  const double horizon_ns = static_cast<double>(spec.horizon_ns());
  Eigen::Vector3d ypr_left = Eigen::Vector3d::Zero(), ypr_right = Eigen::Vector3d::Zero();
  for (int i = 1; i <= spec.k; ++i) {
    // Step i at s_i = t + (i / k) * horizon.
    const int64_t s_ns = t_ns_[t] + std::llround(horizon_ns * i / spec.k);
    int64_t j;
    double alpha;
    locate(s_ns, j, alpha);
    ArmsTarget target;
    if (alpha == 0) {
      target.T_cam_ee_left = T_cam_world * T_world_ee_left_[j];
      target.T_cam_ee_right = T_cam_world * T_world_ee_right_[j];
      target.gripper_left = gripper_[2 * j];
      target.gripper_right = gripper_[2 * j + 1];
    } else {
      target.T_cam_ee_left = T_cam_world * geo::interpolate(T_world_ee_left_[j], T_world_ee_left_[j + 1], alpha);
      target.T_cam_ee_right = T_cam_world * geo::interpolate(T_world_ee_right_[j], T_world_ee_right_[j + 1], alpha);
      target.gripper_left = (1 - alpha) * gripper_[2 * j] + alpha * gripper_[2 * j + 2];
      target.gripper_right = (1 - alpha) * gripper_[2 * j + 1] + alpha * gripper_[2 * j + 3];
    }
    // Angles are unwrapped against the previous step (kept in double).
    float* step = out + static_cast<int64_t>(i - 1) * D;
    const Eigen::Vector3d prev_left = ypr_left, prev_right = ypr_right;
    encode_step_impl(target, spec.rotation, step, i > 1 ? &prev_left : nullptr, i > 1 ? &prev_right : nullptr,
                     &ypr_left, &ypr_right);
  }
}

std::vector<float> EpisodePoses::action_chunk(int64_t t, const ChunkSpec& spec) const {
  std::vector<float> out(static_cast<size_t>(spec.k) * spec.dims());  // [k, D]
  action_chunk(t, spec, out.data());
  return out;
}

void EpisodePoses::proprio(int64_t t, RotationRep rep, float* out) const {
  if (t < 0 || t >= length()) fail(source_, ": frame ", t, " is outside the episode (length ", length(), ")");
  const geo::SE3 T_cam_world = T_world_cam_[t].inverse();
  ArmsTarget target;
  target.T_cam_ee_left = T_cam_world * T_world_ee_left_[t];
  target.T_cam_ee_right = T_cam_world * T_world_ee_right_[t];
  target.gripper_left = gripper_[2 * t];
  target.gripper_right = gripper_[2 * t + 1];
  encode_step(target, rep, out);
}

std::vector<float> EpisodePoses::proprio(int64_t t, RotationRep rep) const {
  std::vector<float> out(step_dims(rep));  // [D]
  proprio(t, rep, out.data());
  return out;
}

void encode_step(const ArmsTarget& target, RotationRep rep, float* out, const Eigen::Vector3d* previous_ypr_left,
                 const Eigen::Vector3d* previous_ypr_right) {
  encode_step_impl(target, rep, out, previous_ypr_left, previous_ypr_right, nullptr, nullptr);
}

ArmsTarget decode_step(const float* step, RotationRep rep, const std::string& context) {
  for (int i = 0; i < step_dims(rep); ++i) {
    if (!std::isfinite(step[i])) fail(context, ": value ", i, " = ", step[i], " is not finite");
  }
  ArmsTarget target;
  const int n = decode_arm(step, rep, context + " (left)", target.T_cam_ee_left, target.gripper_left);
  decode_arm(step + n, rep, context + " (right)", target.T_cam_ee_right, target.gripper_right);
  return target;
}

}  // namespace egowam::data
