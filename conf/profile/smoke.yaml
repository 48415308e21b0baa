# Tests: the whole grid in well under a minute.
defaults:
  - thesis
  - _self_
name: smoke
epochs: 2
n_trials: 2
n_folds: 2
refit_seeds: 1
max_recordings: 24
preview: true
