# Model preset `paper`: the predecessor EgoVerse configuration (trunk width 256, 16 blocks,
# 8 heads, 64 action tokens, chunk 100 from data.chunk_k). GPU-sized. Keys: model_config.h.
model:
  image_size: [224, 224]
  action_tokens: 64
  future_tokens: 64
  embodiments:
    robot: {proprio_dim: 14, wrist_cameras: 2}
    human: {proprio_dim: 14, wrist_cameras: 0}
  vision: {base_width: 64, tokens: 16, groups: 16, heads: 8}   # ResNet-18 widths
  proprio: {tokens: 2, hidden: 256}
  trunk: {width: 256, depth: 16, heads: 8, mlp_ratio: 4.0, dropout: 0.1, drop_path: 0.1}
  action_head: {width: 256, depth: 4, heads: 8, steps: 10, tau_min: 0.001}
  loss_weighting: sample  # sample: every sample counts equally | embodiment: the paper's sum of per-embodiment means
  world:
    head: none
    lambda: 1.0
    width: 256
    depth: 4
    heads: 8
    mlp_ratio: 4.0
    steps: 10
    pixel: {channels: 16, size: [28, 28], patch: 2}     # Wan VAE: 16 channels, 8x downsampling
    dino: {tokens: 256, dim: 768, wide_width: 1024, wide_depth: 2, wide_heads: 16}  # ViT-B/14 at 224
    flow3d: {points: 256, frequencies: 6, scale: 10.0}
