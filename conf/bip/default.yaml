# Bayesian Interaction Primitives (thesis 2.1.4, 4.2.2).
mode: robust            # robust (symmetric update on observed rows) | reference (intprim conventions)
criterion: bic          # basis chosen per primitive by aic | bic (thesis 4.2.2)
candidates:             # [type, degree, scale]; segments are 5-12 steps at 5 Hz, so bases stay few
  - [gaussian, 3, 0.08]
  - [gaussian, 4, 0.05]
  - [polynomial, 3, null]
process_var: 1.0e-8
noise_scale: 1.0        # multiplies the observation noise estimated from the demos
controlled_noise: 1.0e4
noise_floor: 1.0e-3     # floor on the per-DOF observation noise (short segments fit exactly)
anchor: true            # condition a fresh primitive once on the robot's own current pose (see README)
