# Variant (tuning=log_lr): the learning rate drawn log-uniformly from the Table A.1 range.
# The thesis gives alpha in [1e-4, 1e-1] without a log scale and its chosen values
# (0.035-0.068) look like uniform draws, so uniform is the default (tuning=random).
defaults:
  - random
  - _self_
space:                  # the whole Table A.1 space, as in random.yaml, except lr's log scale
  latent_dim: {low: 5, high: 20, type: int}
  lam: {low: 0.0, high: 10.0, type: float}
  lr: {low: 1.0e-4, high: 1.0e-1, type: float, log: true}
  dropout: {low: 0.0, high: 0.75, type: float}
