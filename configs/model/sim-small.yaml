# Model preset `sim-small`: one co-training step (32 robot + 32 human, 64x64 images) takes ~0.09 s
# at one thread on a 2-core CPU (bench/RESULTS.md, session 14). Keys: include/egowam/model/model_config.h.
model:
  image_size: [64, 64]
  action_tokens: 4
  future_tokens: 4
  embodiments:
    robot: {proprio_dim: 14, wrist_cameras: 2}
    human: {proprio_dim: 14, wrist_cameras: 0}
  # A 4x4 feature map at 64 px: the max-pool, then stages at 16, 8, 4 and 4 px (last stride 1). Without
  # the pool (stages at 32, 16, 8, 4) the map is the same and a step costs 9.0 instead of 5.3 GFLOP
  # (0.139 vs 0.090 s at 1 thread); robot-only BC scored 40/100 id either way (bench/RESULTS.md, session 14).
  vision: {base_width: 8, tokens: 4, groups: 4, heads: 4, max_pool: true, last_stride: 1}
  proprio: {tokens: 1, hidden: 64}
  trunk: {width: 64, depth: 3, heads: 4, mlp_ratio: 4.0, dropout: 0.0, drop_path: 0.0}
  action_head: {width: 64, depth: 1, heads: 4, steps: 10, tau_min: 0.001}
  loss_weighting: sample  # sample: every sample counts equally | embodiment: the paper's sum of per-embodiment means
  world:
    head: none
    lambda: 1.0
    width: 64
    depth: 1
    heads: 4
    mlp_ratio: 4.0
    steps: 10
    pixel: {channels: 4, size: [8, 8], patch: 2}        # 64x64 frames, 8x VAE downsampling
    dino: {tokens: 16, dim: 384, wide_width: 384, wide_depth: 1, wide_heads: 6}  # ViT-S/16 at 64x64
    flow3d: {points: 64, frequencies: 6, scale: 10.0}   # flow in decimetres
