# Tiny presets for fuzz_config (EGOWAM_CONFIG_DIR while fuzzing): names a fuzzed file's
# `defaults:` can resolve without parsing the repository's full presets every execution.
seed: 0
train: {steps: 2, lr: 1.0e-3, batch: {robot: 4, human: 4}}
model: {trunk: {width: 32, depth: 2}}
