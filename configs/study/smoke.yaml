# Study preset `smoke`: the whole pipeline in a couple of minutes (CI). Keys: include/egowam/eval/study.h.
study:
  robot_episodes: 2
  human_indomain_episodes: 2
  human_wild_episodes: 3
  human_unaligned_episodes: 3
  eval_episodes: 1
  splits: [id, wide]     # id: the robot's lab; wide: the lab over the wide placement range
  seeds: 2               # training seeds of every arm: two, so the paired path over seeds runs
  control_seeds: 1
  placement: 1.0
  human_placement: 1.0
  wide_placement: 1.0
  primary: {a: wam_flow3d_wild, b: bc_wild, split: id}
  paper_effect: 0.08
  blind_arms: [bc_robot, wam_flow3d_wild]
  blind_seeds: 1
  pilot: {seeds: 2, episodes: 2}
  heldout_episodes: 2   # per embodiment, never trained on: the world heads' held-out variance explained
  heldout_samples: 8
  eval_videos: 1
  eval_max_duration_s: 2.0
  image_size: 64
  tracks: 32
  embed_points: 24       # trunk embeddings per embodiment for the projection figure
  embed_k: 5
  world_samples: 2
# Encoders sized so their targets match model/smoke's world head shapes.
targets:
  dino: {image_size: [64, 64]}
  pretrain_vae: {steps: 8, batch: 8, latent_channels: 4, base_channels: 8, max_frames: 200}
  pretrain_dino: {steps: 6, batch: 4, dim: 48, depth: 2, heads: 2, mlp_dim: 96, patch: 16, out_dim: 64,
                  head_hidden: 64, head_bottleneck: 32, local_crops: 2, max_frames: 200}
