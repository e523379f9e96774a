# Model preset `smoke`: a tiny WAM for CI (seconds on a CPU). Keys: include/egowam/model/model_config.h.
model:
  image_size: [64, 64]
  action_tokens: 4
  future_tokens: 4
  embodiments:
    robot: {proprio_dim: 14, wrist_cameras: 2}
    human: {proprio_dim: 14, wrist_cameras: 0}
  vision: {base_width: 8, tokens: 4, groups: 4, heads: 2}
  proprio: {tokens: 1, hidden: 32}
  trunk: {width: 32, depth: 2, heads: 2, mlp_ratio: 2.0, dropout: 0.0, drop_path: 0.0}
  action_head: {width: 32, depth: 1, heads: 2, steps: 10, tau_min: 0.001}
  loss_weighting: sample  # sample: every sample counts equally | embodiment: the paper's sum of per-embodiment means
  world:
    head: none
    lambda: 1.0
    width: 32
    depth: 1
    heads: 2
    mlp_ratio: 2.0
    steps: 10
    pixel: {channels: 4, size: [8, 8], patch: 2}
    dino: {tokens: 16, dim: 48, wide_width: 64, wide_depth: 1, wide_heads: 2}
    flow3d: {points: 16, frequencies: 4, scale: 10.0}
