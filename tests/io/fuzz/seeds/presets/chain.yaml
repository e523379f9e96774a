defaults: [base, train/tiny]
data: {chunk_k: 4, horizon_s: {robot: 1.5}}
