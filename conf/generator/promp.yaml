# Interaction ProMP (Maeda et al., IJRR 2017): one ProMP per class over both agents on the normalised
# joints, conditioned on the observed agent; phase speed by maximum likelihood over a grid of
# time-scalings (no EKF); gated by the recogniser like the BIP library (gating.*).
# regen_bench/methods/generators/promp.py
name: promp
n_speeds: 15            # time-scaling grid: geometric, from the slowest to the fastest training demo ...
speed_margin: 0.25      # ... widened by this fraction each way (phase per step alpha, phase = min(alpha t, 1))
candidates:             # Gaussian bases [type, degree, scale]: the largest the class's demos can fit
  - [gaussian, 3, 0.08]  # (<= median length / 2 functions, the BIP library's rule) and <= max_basis
  - [gaussian, 4, 0.05]
  - [gaussian, 6, 0.025]
  - [gaussian, 8, 0.015]
  - [gaussian, 12, 0.007]
max_basis: 12           # cap: the filter state is n_speeds x (D B)^2 numbers per class
prior_reg: 1.0e-4       # added to the diagonal of the demos' weight covariance (fewer demos than weights)
noise_floor: 1.0e-3     # floor on the observed DOFs' noise variance (the demos' fit residuals)
