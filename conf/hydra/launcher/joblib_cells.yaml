# @package hydra.launcher
# Cells in parallel on one machine, one torch thread each: hydra/launcher=joblib_cells
defaults:
  - joblib
n_jobs: 2
