defaults: [loop]
seed: 1
