# Simulator defaults (egowam::sim). Recording and evaluation read these keys.
sim:
  task: cup-on-saucer
  image_size: 64          # ego and wrist images, square
  fps: 30                 # control and recording rate (physics steps 1/480 s)
  track_points: 64        # ground-truth 3D track points per episode
  track_query_every: 30   # frames between track query frames
  eval:
    seeds_id: 50          # first N of the fixed id seed list
    seeds_ood: 50         # first N of the fixed ood seed list
