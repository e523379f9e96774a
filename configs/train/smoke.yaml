# Training preset `smoke`: a few steps, for CI. Keys: include/egowam/train/{trainer,loader}.h.
train:
  steps: 10
  lr: 1.0e-3
  warmup_steps: 2
  min_lr_ratio: 0.1
  weight_decay: 0.05
  betas: [0.9, 0.95]
  grad_clip: 1.0
  ema_decay: 0.0
  log_every: 5
  diagnostics_every: 5     # per-embodiment gradient norms and cosines (train/trainer.h)
  checkpoint_every: 0
  keep_checkpoints: 2
  device: cpu
  batch: {robot: 4, human: 4}
  loader: {workers: 2, depth: 4}
  augment: {enabled: true, shift_px: 4, jitter: 0.1, shift_cached_targets: false}  # the shift moves flow3d queries with the image; cached latents and features cannot move
