# @package _global_
# The method grid (issue 26): recogniser x generator, No Seg and Seg, on one data set (data=...):
#   python -m regen_bench +sweep=methods data=nuisi profile=quick
# Its own sweep folder (results/<data>-<profile>-methods/); cells <recognizer>-<seg> (generator=bip)
# and <recognizer>+<generator>-<seg>; the leaderboard table ranks them (regen-report).
sweep_name: ${data.name}-${profile.name}-methods
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      segmentation: noseg,seg
      recognizer: linear,cl,rwae_cl,mtl_rwae
      generator: bip,promp,regressor
