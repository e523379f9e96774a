# Study preset `sim-small`: the core arms for one task on a 2-core CPU. 100 robot demos, 3000
# steps per arm (configs/train/sim-small.yaml); wild human data is 2:1 (the paper's ~10:1 would be
# 1000 episodes). Objects are placed in 0.35 of the task's range (study.placement), calibrated on
# robot-only BC alone, on seeds outside every split's list: at 0.5 it scored 20/100 id
# (seeds 8000000:100), at 0.35 41/100 and 51/100 with two training seeds (bench/RESULTS.md,
# session 12); the full range gave 10 %. Measured: 58m04s for the core arms from nothing (--jobs 2,
# session 14, with the max-pool, last-stride-1 stem of configs/model/sim-small.yaml).
#
# Seeds are the unit of analysis (issue 43): every arm trains on study.seeds seeds, the one-factor
# controls on study.control_seeds, all evaluated on the same episode seeds. The robot data stays at
# placement 0.35; the human data covers the task's full range, which the `wide` split tests.
study:
  robot_episodes: 100
  human_indomain_episodes: 100
  human_wild_episodes: 200
  human_unaligned_episodes: 200
  placement: 0.35        # object placement range scale of the robot data and the id split
  human_placement: 1.0   # the human data's: the task's full range
  wide_placement: 1.0    # the wide split's: spatial generalisation that only the human data covers
  eval_episodes: 100     # per split, the same for every arm x seed
  splits: [id, wide]     # id: the robot's lab; wide: the lab over the full placement range
  seeds: 8
  control_seeds: 4
  primary: {a: wam_flow3d_wild, b: bc_wild, split: id}  # tested alone at 5 %, named before the run
  paper_effect: 0.08     # the paper's +20-30 % relative in-distribution gain, in absolute success here
  blind_arms: [bc_robot, wam_flow3d_wild]
  blind_seeds: 2
  pilot: {seeds: 6, episodes: 100}  # study --pilot: calibration seeds (split calib), never an evaluation split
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
