# bench preset `peer-paper`: the `paper` configuration of the side-by-side harness
# (../shared/peer/egowam_args.sh, EGOWAM_PAPER; copy in tests/data/peer_egowam_args.sh). Base:
# `paper`. 224x224, trunk 256 x 16 blocks x 8 heads, 64 action tokens, chunk 100, flow head 128
# wide x 6 blocks x 4 heads; no world head and one future token; batch 4 per embodiment.
# tests/model/bench_presets_test.cpp checks it against the harness's overrides.
defaults: [paper]
data:
  chunk_k: 100
model:
  image_size: [224, 224]
  action_tokens: 64
  future_tokens: 1
  embodiments:
    robot: {proprio_dim: 14}
    human: {proprio_dim: 12}
  vision: {base_width: 64, tokens: 16, heads: 8}
  proprio: {tokens: 16, hidden: 256}
  trunk: {width: 256, depth: 16, heads: 8, mlp_ratio: 4.0, dropout: 0.0, drop_path: 0.1}
  action_head: {width: 128, depth: 6, heads: 4, steps: 10}
  world: {head: none}
