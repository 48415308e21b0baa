# @package hydra.launcher
# Cells as local submitit jobs: hydra/launcher=submitit_local_cells.
# submitit_local starts every job at once; the cap on concurrently computing
# cells is max_parallel_cells (machine-wide slots), one torch thread each.
defaults:
  - submitit_local
timeout_min: 600
cpus_per_task: 1
submitit_folder: ${paths.sweeps}/${sweep_name}/submitit/%j
