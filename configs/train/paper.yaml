# Training preset `paper`: the GPU configuration (batch and steps of the predecessor code scale).
train:
  steps: 100000
  lr: 1.0e-4
  warmup_steps: 1000
  min_lr_ratio: 0.1
  weight_decay: 0.05
  betas: [0.9, 0.95]
  grad_clip: 1.0
  ema_decay: 0.999
  log_every: 100
  diagnostics_every: 500   # per-embodiment gradient norms and cosines (train/trainer.h)
  checkpoint_every: 5000
  keep_checkpoints: 3
  device: cuda
  precision: auto  # bf16 autocast on CUDA, fp32 on the CPU
  batch: {robot: 64, human: 64}
  loader: {workers: 8, depth: 16}
  augment: {enabled: true, shift_px: 8, jitter: 0.1, shift_cached_targets: false}  # the shift moves flow3d queries with the image; cached latents and features cannot move
