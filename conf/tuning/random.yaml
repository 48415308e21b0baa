# Optuna random search inside each cell over the Table A.1 domains.
sampler: random
storage: null           # null: a journal file under ${paths.sweeps}; or an RDB URL (postgresql+psycopg://...)
space:
  latent_dim: {low: 5, high: 20, type: int}
  lam: {low: 0.0, high: 10.0, type: float}
  lr: {low: 1.0e-4, high: 1.0e-1, type: float}   # uniform, as Table A.1 gives it (tuning=log_lr: log-uniform)
  dropout: {low: 0.0, high: 0.75, type: float}
batched: true           # train a search's fits (trials x folds, then the refit seeds) as one batch; false: one at a time
refit_epochs: search     # the refit trains for the search's median validation-best epoch (thesis Table A.1 note: stopped early) | full: every epoch
