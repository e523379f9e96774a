# Aligned action channel defaults (paper Sec. 3.1).
data:
  horizon_s: {human: 1.0, robot: 1.5}  # per embodiment name; any other embodiment needs its own entry
  chunk_k: 100
  rotation: ypr  # ypr (14-D) or rot6d (20-D)
  # embodiments: [robot, human]  # when set, `egowam stats` requires episodes of each; default: those present
  stats:
    q_low: 0.01   # -> -1
    q_high: 0.99  # -> +1
    clip: 2.0     # |normalised value| bound (0: none)
    # A dimension whose q01-q99 range is below its floor is degenerate: normalised to 0.
    floor: {position: 0.001, rotation: 0.0087, gripper: 0.001}  # metres, radians (0.5 deg), closure
    bins: 4096          # histogram bins per pass (exact quantiles by histogram narrowing)
    buffer_values: 4194304  # values held for the final exact selection (bounded memory)
