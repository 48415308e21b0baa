# Bayesian Interaction Primitives (thesis 2.1.4, 4.2.2).
mode: robust            # robust (symmetric update on observed rows) | reference (intprim conventions)
criterion: bic          # basis chosen per primitive by aic | bic (thesis 4.2.2)
selection: intprim      # intprim (thesis: criterion with intprim's fixed residual variance 0.05) | bic (BIC,
                        # residual variance estimated from the demos) | cv (basis cap and noise scale by
                        # cross-validated controlled-agent MSE on the training folds; bip=tuned)
candidates:             # [type, degree, scale (variance)]: few bases for 5-12-step segments, many for
  - [gaussian, 3, 0.08]  # 22-75-step whole NoSeg interactions with repetitions; BIC chooses per primitive
  - [gaussian, 4, 0.05]
  - [gaussian, 6, 0.025]
  - [gaussian, 8, 0.015]
  - [gaussian, 12, 0.007]
  - [gaussian, 16, 0.004]
  - [gaussian, 20, 0.0028]
  - [gaussian, 24, 0.002]
  - [polynomial, 3, null]
  - [polynomial, 5, null]
process_var: 1.0e-8
noise_scale: 1.0        # multiplies the observation noise estimated from the demos (selection cv chooses it)
controlled_noise: 1.0e4
noise_floor: 1.0e-3     # floor on the per-DOF observation noise (short segments fit exactly)
anchor: false           # thesis: observed agent only; bip=anchored conditions a fresh primitive once on the robot's pose
# Filter and library (regen_bench/bip/options.py; README "Ensemble and particle-filter BIPs"):
filter: ekf             # ekf (thesis) | enkf (ensemble BIP) | pf (particle filter)
ensemble_init: demos    # enkf/pf members: demos (training weights, cycled) | prior (draws of the fitted prior)
ensemble_size: null     # enkf members (null: the number of demos; >= 2, >= n demos with demos)
n_particles: null       # pf particles (null: the number of demos; >= n demos with demos)
resample_ratio: 0.5     # pf: resample (systematic) when the effective sample size < ratio * particles
roughening: 0.2         # pf robust mode: jitter N(0, h^2 Sigma_particles) after resampling (0: none)
library: per_class      # per_class (thesis: gated library) | single (one primitive, no classifier; noseg only)
