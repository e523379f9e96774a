# Study preset `sim-small`: the core arms for one task on a 2-core CPU. 100 robot demos are
# what robot-only BC needed to leave 0 % here; wild human data is 2:1 (the paper's ~10:1
# would be 1000 episodes, past the 90-minute budget with every arm trained).
study:
  robot_episodes: 100
  human_indomain_episodes: 100
  human_wild_episodes: 200
  human_unaligned_episodes: 200
  eval_episodes: 20
  eval_videos: 2
  eval_max_duration_s: 15.0
  embed_points: 200
  embed_k: 10
  world_samples: 4
  image_size: 64
  tracks: 256
targets:
  dino: {image_size: [64, 64]}
  pretrain_vae: {steps: 300, latent_channels: 4}
  pretrain_dino: {steps: 300, dim: 96, patch: 16}
model:
  world:
    dino: {tokens: 16, dim: 96}
