# Training preset `sim-small`: batch 32 robot + 16 human, sized for a 2-core CPU (the robot half
# sets the step count: robot-only BC needs ~3000 steps here, 1500: 0-10 % id, 3000: 20-45 %).
train:
  steps: 3000
  lr: 3.0e-4
  warmup_steps: 50
  min_lr_ratio: 0.1
  weight_decay: 0.05
  betas: [0.9, 0.95]
  grad_clip: 1.0
  ema_decay: 0.0
  log_every: 20
  diagnostics_every: 100   # per-embodiment gradient norms and cosines (train/trainer.h): 2 extra backward passes
  checkpoint_every: 1000
  keep_checkpoints: 2
  device: cpu
  batch: {robot: 32, human: 16}
  loader: {workers: 2, depth: 4}
  augment: {enabled: true, shift_px: 4, jitter: 0.1, shift_cached_targets: false}  # the shift moves flow3d queries with the image; cached latents and features cannot move
