# bench preset `peer-small`: the `small` configuration of the side-by-side harness
# (../shared/peer/egowam_args.sh, EGOWAM_SMALL; copy in tests/data/peer_egowam_args.sh), so that
# `egowam bench model --compare` and the harness time the same architecture. Base: `paper`.
# 64x64, ResNet-18 stems (16 tokens each), trunk 128 x 4 blocks x 4 heads, 16 action tokens,
# chunk 16, flow head 128 wide x 6 blocks x 4 heads; no world head and one future token
# (egowam's minimum; the peer has none); batch 32 per embodiment (bench model --compare).
# tests/model/bench_presets_test.cpp checks it against the harness's overrides.
defaults: [paper]
data:
  chunk_k: 16
model:
  image_size: [64, 64]
  action_tokens: 16
  future_tokens: 1
  embodiments:
    robot: {proprio_dim: 14}
    human: {proprio_dim: 12}
  vision: {base_width: 64, tokens: 16, heads: 4}
  proprio: {tokens: 16, hidden: 128}
  trunk: {width: 128, depth: 4, heads: 4, mlp_ratio: 4.0, dropout: 0.0, drop_path: 0.1}
  action_head: {width: 128, depth: 6, heads: 4, steps: 10}
  world: {head: none}
