train:
  steps: 1
  betas: [0.9, 0.95]
  loader: {workers: 1, depth: 2}
