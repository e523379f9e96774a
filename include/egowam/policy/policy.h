#pragma once
// Action-only policy (paper Sec. 4.3): built from a checkpoint WITHOUT the world head; maps
// one raw observation to a de-normalised action chunk in the ego-camera frame at t.
// Torch-free (pimpl), so the CLI and the simulator can include it cheaply.
#include <Eigen/Core>
#include <Eigen/StdVector>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "egowam/model/model_config.h"

namespace egowam::policy {

/// A borrowed RGB image, row-major [H, W, 3] uint8.
struct ImageU8 {
  const uint8_t* data = nullptr;
  int height = 0, width = 0;
};

/// One raw observation.
struct Observation {
  std::string embodiment;       // "robot", "human", ...
  ImageU8 ego;                  // resized to the model's image size if needed
  std::vector<ImageU8> wrist;   // {left, right} for embodiments with wrist cameras, else empty
  std::vector<float> proprio;   // raw (un-normalised), the data's proprio layout
};

/// An action chunk [k, d_a] row-major, in the data's action layout (data/action_chunk.h),
/// poses in the ego-camera frame at t.
struct ActionChunk {
  int64_t steps = 0, dims = 0;
  std::vector<float> values;
  float at(int64_t step, int64_t dim) const { return values[static_cast<size_t>(step * dims + dim)]; }
};

/// One chunk step as absolute poses in the world frame (4x4 homogeneous).
struct WorldStep {
  Eigen::Matrix4d T_world_ee_left = Eigen::Matrix4d::Identity(), T_world_ee_right = Eigen::Matrix4d::Identity();
  double gripper_left = 0, gripper_right = 0;  // 0 open, 1 closed
};
using WorldSteps = std::vector<WorldStep, Eigen::aligned_allocator<WorldStep>>;

struct PolicyOptions {
  /// Euler steps; 0: the checkpoint's model.action_head.steps.
  int64_t steps = 0;
  /// Seed of the policy's noise generator: the same seed gives the same chunks.
  uint64_t seed = 0;
  /// Intra-op threads; 0 leaves the process setting alone.
  int threads = 0;
  /// "auto": the checkpoint's EMA weights when it has them (train.ema_decay > 0), else the
  /// trained ones; "raw": always the trained ones; "ema": the EMA weights or an error.
  std::string weights = "auto";
  /// cpu | cuda | cuda:N (core/device.h). The initial noise is drawn on the CPU whatever the
  /// device, so a seed gives the same draws on every device.
  std::string device = "cpu";
};

/// A generator of the initial action noise: the same seed gives the same draws. A policy owns
/// one (Policy::act(observation)); a caller that interleaves several streams over one policy
/// (a server's clients) keeps one per stream and passes it to Policy::act.
class NoiseStream {
 public:
  explicit NoiseStream(uint64_t seed = 0);
  /// Restarts the stream at `seed`.
  void reseed(uint64_t seed);

 private:
  friend class Policy;
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

class Policy {
 public:
  /// Loads `checkpoint_dir` (weights.safetensors, config.yaml, stats.json); the world head is not
  /// built and its weights are not read. Throws egowam::Error naming the file on problems.
  static Policy load(const std::string& checkpoint_dir, const PolicyOptions& options = {});
  Policy(Policy&&) noexcept;
  Policy& operator=(Policy&&) noexcept;
  ~Policy();

  /// The de-normalised chunk for one observation; draws the initial noise from the
  /// policy's generator. Throws egowam::Error on an unknown embodiment or wrong sizes.
  ActionChunk act(const Observation& observation);
  /// The same, drawing the initial noise from `noise` instead of the policy's own stream.
  ActionChunk act(const Observation& observation, NoiseStream& noise);
  /// The chunks of several observations of one embodiment in one batched forward pass, the
  /// i-th drawing its initial noise from noise[i] (as act(observations[i], *noise[i]) would):
  /// equal to the one-by-one chunks up to the rounding of batched kernels (tests: <= 1e-5).
  std::vector<ActionChunk> act_batch(const std::vector<const Observation*>& observations,
                                     const std::vector<NoiseStream*>& noise);
  /// The chunk as absolute world-frame poses, T_world_ee = T_world_cam * T_cam_ee, given the
  /// ego camera's pose at t (decoded with the checkpoint's data.rotation).
  WorldSteps world_poses(const ActionChunk& chunk, const Eigen::Matrix4d& T_world_cam) const;
  /// Restarts the noise generator at `seed`.
  void reseed(uint64_t seed);

  int64_t parameter_count() const;
  /// Whether the loaded weights are the EMA ones.
  bool uses_ema() const;
  int64_t chunk_steps() const;
  int64_t action_dims() const;
  std::vector<std::string> embodiments() const;
  /// The model's settings (image size, embodiments and their inputs, chunk length).
  const model::ModelConfig& model_config() const;

 private:
  struct Impl;
  explicit Policy(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace egowam::policy
