# @package _global_
# The multimodal baseline (issue 17): ONE ensemble BIP over all training interactions (whole
# interactions, so segmentation=noseg), no classifier and no gate, on raw joints (CL) and on the
# RWAE latent space (RWAE + CL): python -m regen_bench +sweep=single
# Its rows appear in Table 4.4 labelled "library=single filter=enkf", beside the gated library.
sweep_name: ${data.name}-${profile.name}-single
bip:
  library: single
  filter: enkf
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      segmentation: noseg    # seg/segw are a configuration error with library=single
      model: rwae_cl,cl
