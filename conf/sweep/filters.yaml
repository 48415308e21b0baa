# @package _global_
# The BIP filters on the grid's CL and RWAE + CL cells: python -m regen_bench +sweep=filters
# Each filter writes its own sweep folder (results/<data>-<profile>-<filter>/), so the three
# filters' records sit side by side; the report labels the EnKF/PF rows "filter=enkf"/"filter=pf".
sweep_name: ${data.name}-${profile.name}-${bip.filter}
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      bip.filter: ekf,enkf,pf
      segmentation: seg,segw,noseg
      model: rwae_cl,cl
