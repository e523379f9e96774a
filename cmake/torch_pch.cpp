// Carries the precompiled <torch/torch.h> that every torch library of egowam reuses.
