# @package hydra.launcher
# Cells as Slurm jobs: hydra/launcher=slurm_cells hydra.launcher.partition=<yours>.
# Share one cell's Optuna study across jobs/machines with tuning.storage=<RDB URL>,
# and keep paths.sweeps on a shared filesystem so the stage cache is shared too.
defaults:
  - submitit_slurm
timeout_min: 720
cpus_per_task: 2
mem_gb: 8
array_parallelism: 9
submitit_folder: ${paths.sweeps}/${sweep_name}/submitit/%j
