# Study preset `sim-small`: the core arms for one task on a 2-core CPU. 100 robot demos, 3000
# steps per arm (configs/train/sim-small.yaml); wild human data is 2:1 (the paper's ~10:1 would be
# 1000 episodes). Objects are placed in 0.35 of the task's range (study.placement), calibrated on
# robot-only BC alone, on seeds outside every split's list: at 0.5 it scored 20/100 id
# (seeds 8000000:100), at 0.35 41/100 and 51/100 with two training seeds (bench/RESULTS.md,
# session 12); the full range gave 10 %. Measured: 58m04s for the core arms from nothing (--jobs 2,
# session 14, with the max-pool, last-stride-1 stem of configs/model/sim-small.yaml).
study:
  robot_episodes: 100
  human_indomain_episodes: 100
  human_wild_episodes: 200
  human_unaligned_episodes: 200
  placement: 0.35        # object placement range scale for every dataset and every eval split
  eval_episodes: 50      # 20 could not tell a 12 % policy from 0 % (bench/RESULTS.md, session 4)
  splits: [id, wild, ood]  # id: the robot's lab; wild: the wild human data's scenes and cups; ood: fully novel
  heldout_episodes: 10   # per embodiment, never trained on: the world heads' held-out variance explained
  heldout_samples: 64
  eval_videos: 2
  embed_points: 200
  embed_k: 10
  world_samples: 4
  image_size: 64
  tracks: 256
targets:
  dino: {image_size: [64, 64]}
  # 300 steps at kl_weight 1e-3 decoded to grey blurs without the objects (2026-12-13 report,
  # world_wam_pixel_wild.png): more steps and a lighter KL so the latents keep the scene.
  pretrain_vae: {steps: 1500, latent_channels: 4, kl_weight: 1.0e-4}
  pretrain_dino: {steps: 300, dim: 96, patch: 16}
model:
  world:
    dino: {tokens: 16, dim: 96, wide_width: 128, wide_heads: 4}  # the 384-wide head cost 0.32 s/step, 128: 0.23 s
