# The thesis protocol (Section 4.2.1, Appendix A).
name: thesis
epochs: 750
batch_size: 40
n_trials: 5
n_folds: 3
test_fraction: 0.2
refit_seeds: 3
patience: null
max_recordings: null
preview: false          # true: a smoke-grade preview; the run's first log lines say so
