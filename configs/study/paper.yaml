# Study preset `paper`: GPU sizes (not run on the CPU machine).
study:
  robot_episodes: 100
  human_indomain_episodes: 100
  human_wild_episodes: 1000
  human_unaligned_episodes: 1000
  eval_episodes: 50
  splits: [id, wild, ood]  # id: the robot's lab; wild: the wild human data's scenes and cups; ood: fully novel
  heldout_episodes: 10   # per embodiment, never trained on: the world heads' held-out variance explained
  heldout_samples: 64
  eval_videos: 4
  image_size: 224
  tracks: 1024
