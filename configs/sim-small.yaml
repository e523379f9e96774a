# sim-small: sized for a 2-core CPU. Each area adds its file under configs/<area>/ to `defaults`.
defaults: [data/default, model/sim-small, targets/default, io/demo, train/sim-small, study/sim-small]
seed: 0
data:
  chunk_k: 16
  # The robot's gripper roll in the ego-camera frame sits at +-pi: as a ypr angle it wraps
  # between episodes and a regressed mean flips the wrist. rot6d is continuous there.
  rotation: rot6d
model:
  embodiments:
    robot: {proprio_dim: 20}
    human: {proprio_dim: 20}
