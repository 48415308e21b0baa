# @package _global_
# The 3 x 3 ablation grid of thesis Table 4.2: python -m regen_bench +sweep=ablation
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      segmentation: seg,segw,noseg
      model: mtl_rwae,rwae_cl,cl
