# Beyond the thesis (bip=tuned): the basis size cap and the measurement-noise scale are chosen
# per library by cross-validated controlled-agent MSE on the training split's folds
# (regen_bench/pipeline/library_cv.py; README "Half-cycle demos and the noise recipe").
defaults:
  - default
  - _self_
selection: cv
