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
# Filter and library (regen_bench/bip/options.py; README "Ensemble and particle-filter BIPs"):
filter: ekf             # ekf (thesis) | enkf (ensemble BIP) | pf (particle filter)
ensemble_init: demos    # enkf/pf members: demos (training weights, cycled) | prior (draws of the fitted prior)
ensemble_size: null     # enkf members (null: the number of demos; >= 2, >= n demos with demos)
n_particles: null       # pf particles (null: the number of demos; >= n demos with demos)
resample_ratio: 0.5     # pf: resample (systematic) when the effective sample size < ratio * particles
roughening: 0.2         # pf robust mode: jitter N(0, h^2 Sigma_particles) after resampling (0: none)
library: per_class      # per_class (thesis: gated library) | single (one primitive, no classifier; noseg only)
