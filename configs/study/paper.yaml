# Study preset `paper`: GPU sizes (not run on the CPU machine).
study:
  robot_episodes: 100
  human_indomain_episodes: 100
  human_wild_episodes: 1000
  human_unaligned_episodes: 1000
  eval_episodes: 50
  splits: [id, wild, ood, wide]  # id: the robot's lab; wild: the wild human data's scenes and cups; ood: fully novel; wide: full placement range
  placement: 1.0
  human_placement: 1.0
  wide_placement: 1.0
  seeds: 10
  control_seeds: 5
  primary: {a: wam_flow3d_wild, b: bc_wild, split: id}
  paper_effect: 0.08
  blind_arms: [bc_robot, wam_flow3d_wild]
  blind_seeds: 2
  pilot: {seeds: 6, episodes: 100}
  heldout_episodes: 10   # per embodiment, never trained on: the world heads' held-out variance explained
  heldout_samples: 64
  eval_videos: 4
  image_size: 224
  tracks: 1024
