# A few minutes for the whole grid on a 2-core CPU (the README's first run).
defaults:
  - thesis
  - _self_
name: quick
epochs: 12
n_trials: 2
refit_seeds: 1
max_recordings: 96
preview: true
