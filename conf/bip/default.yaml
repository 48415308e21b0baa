# Bayesian Interaction Primitives (thesis 2.1.4, 4.2.2).
mode: robust            # robust (symmetric update on observed rows) | reference (intprim conventions)
criterion: aic          # basis chosen per primitive by aic | bic
candidates:             # [type, degree, scale]
  - [gaussian, 6, 0.02]
  - [gaussian, 8, 0.02]
  - [gaussian, 10, 0.01]
  - [sigmoidal, 8, 0.05]
  - [polynomial, 6, null]
process_var: 1.0e-8
noise_scale: 1.0        # multiplies the observation noise estimated from the demos
controlled_noise: 1.0e4
