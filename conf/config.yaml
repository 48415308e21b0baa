# regen_bench main configuration: one grid cell = one job.
# Axes of variation are config groups; a sweep (conf/sweep/*.yaml) enumerates them.
defaults:
  - data: synthetic
  - segmentation: seg
  - model: mtl_rwae
  - recognizer: null    # recognizer=<name>: the same as model=<name> (conf/recognizer/); linear too
  - generator: bip      # bip (gated BIP library, settings in bip.*) | promp | regressor (conf/generator/)
  - bip: default
  - gating: default
  - tuning: random
  - profile: quick
  - _self_

seed: 0                 # run seed: cell, trial, fold and refit seeds derive from it
device: cpu             # torch device for training (cpu | cuda)
cache: true             # content-addressed stage cache under ${paths.sweeps}/cache
networks: train         # train: search + refit each network stage (or reuse the cache) | reference: take the committed refit networks of the reference cells (paths.networks); a stage no reference cell trained is an error
torch_threads: 1        # torch threads per job (1 when jobs run in parallel)
max_parallel_cells: 2   # cap on cells computing at once on one machine (any launcher)
sweep_name: ${data.name}-${profile.name}
paths:
  results: results
  sweeps: sweeps
  networks: results/reference-networks   # the committed reference networks (python -m regen_bench.reference_nets)

progress: true          # tqdm bars per training (epochs, losses) on stderr

records:                # what a cell's record keeps besides its metrics
  learning_curves: all  # all: history.csv holds every epoch of the refits and of every search trial x fold | refit: the refits' only (the search curves stay in the stage cache; the committed thesis-profile references use it, for size)

evaluation:             # outer cross-validation (README: "Outer cross-validation over subject groups")
  outer_folds: 1        # 1: the thesis's single train/test split; K > 1: K outer folds, each recording tested once
  outer_search: each    # each: every fold searches anew | first: folds > 0 refit fold 0's choice (leaks)

hydra:
  callbacks:
    summary:
      _target_: regen_bench.tracking.summary.SweepSummary
  run:
    dir: ${paths.sweeps}/${sweep_name}/runs/${model.name}-${segmentation.name}
  sweep:
    dir: ${paths.sweeps}/${sweep_name}/multirun
    subdir: ${hydra:job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [sweep, force, seed, paths.results, paths.sweeps, paths.networks, networks, records.learning_curves, profile, data, hydra.launcher.n_jobs, max_parallel_cells, cache, device, progress, tuning.storage]
